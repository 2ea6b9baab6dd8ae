// display() through the headless RasterDisplay: the drawn pixels are where the feature is, on
// grey and colour images, without an X server.

#include <gtest/gtest.h>
#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpDisplayException.h>
#include <visp3/core/vpImage.h>

#include <deformservo/visp/features.hpp>
#include <deformservo/visp/raster_display.hpp>

namespace deformservo::visp {
namespace {

const vpCameraParameters kCam;  // unused by the features: they live in pixels

bool same(const vpRGBa& a, const vpRGBa& b) {
  return a.R == b.R && a.G == b.G && a.B == b.B && a.A == b.A;
}

int countNonZero(const vpImage<unsigned char>& I) {
  int n = 0;
  for (unsigned int i = 0; i < I.getSize(); ++i) n += I.bitmap[i] != 0 ? 1 : 0;
  return n;
}

TEST(VispDisplay, PointIsACrossCentredOnItsPixel) {
  vpImage<unsigned char> I(480, 640, 0);
  RasterDisplay d(I);
  ASSERT_EQ(I.display, &d);
  FeatureMarkerPoint p(0);
  p.buildFrom(320.0, 200.0);  // u = column 320, v = row 200
  p.display(kCam, I, vpColor::white);
  EXPECT_EQ(I[200][320], 255);
  EXPECT_EQ(I[200][317], 255) << "horizontal arm";
  EXPECT_EQ(I[203][320], 255) << "vertical arm";
  EXPECT_EQ(I[320][200], 0) << "u and v not swapped";
  EXPECT_EQ(I[240][400], 0);
  EXPECT_LT(countNonZero(I), 40) << "only the cross";
}

TEST(VispDisplay, LineAngleDrawsTheSegmentBetweenItsMarkers) {
  vpImage<unsigned char> I(480, 640, 0);
  RasterDisplay d(I);
  FeatureLineAngle a(0, 1);
  a.buildFrom(100.0, 100.0, 300.0, 400.0);  // (u, v) of both markers
  a.display(kCam, I, vpColor::white);
  EXPECT_EQ(I[100][100], 255);
  EXPECT_EQ(I[400][300], 255);
  EXPECT_EQ(I[250][200], 255) << "midpoint of the segment";
  EXPECT_EQ(I[100][300], 0) << "off the segment";
  EXPECT_EQ(I[250][400], 0);
}

TEST(VispDisplay, CurvatureDrawsBothSegmentsInColour) {
  vpImage<vpRGBa> I(480, 640, vpRGBa(0, 0, 0, 0));
  RasterDisplay d(I);
  FeatureCurvature c(0, 1, 2);
  c.buildFrom(100.0, 100.0, 300.0, 200.0, 100.0, 300.0);
  c.display(kCam, I, vpColor::red, 1);
  const vpRGBa red = vpColor::red;
  EXPECT_TRUE(same(I[150][200], red)) << "midpoint of s1-s2";
  EXPECT_TRUE(same(I[250][200], red)) << "midpoint of s2-s3";
  EXPECT_TRUE(same(I[200][300], red)) << "s2";
  EXPECT_TRUE(same(I[200][100], vpRGBa(0, 0, 0, 0))) << "no segment s1-s3";
}

TEST(VispDisplay, GreyDrawsTheLuminanceAndDetachesOnDestruction) {
  vpImage<unsigned char> I(100, 100, 0);
  {
    RasterDisplay d(I);
    FeatureMarkerPoint p;
    p.buildFrom(50.0, 50.0);
    p.display(kCam, I, vpColor::red);
    EXPECT_EQ(I[50][50], 76) << "0.299 * 255";
  }
  EXPECT_EQ(I.display, nullptr);
  // Without a display device, display() draws nothing and does not fail.
  FeatureMarkerPoint p;
  p.buildFrom(10.0, 10.0);
  p.display(kCam, I, vpColor::white);
  EXPECT_EQ(I[10][10], 0);
}

TEST(VispDisplay, StandardViSPLoopCallsWork) {
  vpImage<unsigned char> I(60, 80, 7);
  RasterDisplay d(I);
  vpDisplay::display(I);  // displays I over itself: unchanged
  EXPECT_EQ(I[0][0], 7);
  vpDisplay::displayRectangle(I, vpImagePoint(10, 10), 20, 10, vpColor::white, true);
  EXPECT_EQ(I[15][20], 255);
  vpDisplay::flush(I);
  EXPECT_FALSE(vpDisplay::getClick(I, false));
  vpDisplay::setBackground(I, vpColor::black);
  EXPECT_EQ(countNonZero(I), 0);
  EXPECT_THROW(d.init(10, 10), vpDisplayException);
  // Another image shown on this display replaces the pixels (as luminance on grey), and
  // vpDisplay::getImage reads them back in colour.
  vpImage<vpRGBa> red(60, 80, vpColor::red);
  d.displayImage(red);
  EXPECT_EQ(I[30][40], 76);
  vpImage<vpRGBa> back;
  vpDisplay::getImage(I, back);
  ASSERT_EQ(back.getWidth(), 80u);
  EXPECT_TRUE(same(back[30][40], vpRGBa(76, 76, 76, vpRGBa::alpha_default)));
}

}  // namespace
}  // namespace deformservo::visp
