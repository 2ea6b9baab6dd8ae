#pragma once
// A vpDisplay without a window: drawing calls change the pixels of the attached image.

#include <string>

#include <visp3/core/vpDisplay.h>
#include <visp3/core/vpImage.h>

namespace deformservo::visp {

/**
 * Headless display device: after init(I), ViSP's vpDisplay::display*(I, ...) functions (and so
 * every feature's display()) draw into I's pixels with vpImageDraw instead of a window. For
 * overlays on synthetic camera images, videos and tests without an X server. Events (clicks,
 * keys) never happen; text is not rendered. On a grey image a colour is drawn as its luminance.
 *
 * \code
 * #include <deformservo/visp/feature_marker_point.hpp>
 * #include <deformservo/visp/raster_display.hpp>
 *
 * int main() {
 *   vpImage<unsigned char> I(480, 640, 0);
 *   deformservo::visp::RasterDisplay d(I);  // I.display = &d
 *   deformservo::visp::FeatureMarkerPoint p(0);
 *   p.buildFrom(320.0, 240.0);
 *   p.display(vpCameraParameters(), I, vpColor::white);  // a cross centred on (u, v)
 *   return I[240][320] == 255 ? 0 : 1;
 * }
 * \endcode
 */
class RasterDisplay final : public vpDisplay {
 public:
  RasterDisplay() = default;
  explicit RasterDisplay(vpImage<unsigned char>& I) { init(I); }
  explicit RasterDisplay(vpImage<vpRGBa>& I) { init(I); }
  RasterDisplay(const RasterDisplay&) = delete;
  RasterDisplay& operator=(const RasterDisplay&) = delete;
  /// Detaches from the image.
  ~RasterDisplay() override;

  /// Attaches to I (I.display = this); I must outlive the display or be detached by
  /// closeDisplay().
  void init(vpImage<unsigned char>& I, int x = -1, int y = -1,
            const std::string& title = "") override;
  void init(vpImage<vpRGBa>& I, int x = -1, int y = -1, const std::string& title = "") override;
  /// Without an image there is nothing to draw into: throws vpDisplayException.
  void init(unsigned int width, unsigned int height, int x = -1, int y = -1,
            const std::string& title = "") override;

  void clearDisplay(const vpColor& color = vpColor::white) override;
  void closeDisplay() override;
  void displayArrow(const vpImagePoint& ip1, const vpImagePoint& ip2,
                    const vpColor& color = vpColor::white, unsigned int w = 4, unsigned int h = 2,
                    unsigned int thickness = 1) override;
  void displayCharString(const vpImagePoint& ip, const char* text,
                         const vpColor& color = vpColor::green) override;
  void displayCircle(const vpImagePoint& center, unsigned int radius, const vpColor& color,
                     bool fill = false, unsigned int thickness = 1) override;
  void displayCross(const vpImagePoint& ip, unsigned int size, const vpColor& color,
                    unsigned int thickness = 1) override;
  void displayDotLine(const vpImagePoint& ip1, const vpImagePoint& ip2, const vpColor& color,
                      unsigned int thickness = 1) override;
  void displayLine(const vpImagePoint& ip1, const vpImagePoint& ip2, const vpColor& color,
                   unsigned int thickness = 1) override;
  void displayImage(const vpImage<unsigned char>& I) override;
  void displayImage(const vpImage<vpRGBa>& I) override;
  void displayImageROI(const vpImage<unsigned char>& I, const vpImagePoint& iP, unsigned int width,
                       unsigned int height) override;
  void displayImageROI(const vpImage<vpRGBa>& I, const vpImagePoint& iP, unsigned int width,
                       unsigned int height) override;
  void displayPoint(const vpImagePoint& ip, const vpColor& color,
                    unsigned int thickness = 1) override;
  void displayRectangle(const vpImagePoint& topLeft, unsigned int width, unsigned int height,
                        const vpColor& color, bool fill = false,
                        unsigned int thickness = 1) override;
  void displayRectangle(const vpImagePoint& topLeft, const vpImagePoint& bottomRight,
                        const vpColor& color, bool fill = false,
                        unsigned int thickness = 1) override;
  void displayRectangle(const vpRect& rectangle, const vpColor& color, bool fill = false,
                        unsigned int thickness = 1) override;
  void flushDisplay() override {}
  void flushDisplayROI(const vpImagePoint&, unsigned int, unsigned int) override {}
  bool getClick(bool = true) override { return false; }
  bool getClick(vpImagePoint&, bool = true) override { return false; }
  bool getClick(vpImagePoint&, vpMouseButton::vpMouseButtonType&, bool = true) override {
    return false;
  }
  bool getClickUp(vpImagePoint&, vpMouseButton::vpMouseButtonType&, bool = true) override {
    return false;
  }
  bool getKeyboardEvent(bool = true) override { return false; }
  bool getKeyboardEvent(std::string&, bool = true) override { return false; }
  bool getPointerMotionEvent(vpImagePoint&) override { return false; }
  bool getPointerPosition(vpImagePoint&) override { return false; }
  unsigned int getScreenHeight() override { return m_height; }
  void getScreenSize(unsigned int& width, unsigned int& height) override {
    width = m_width;
    height = m_height;
  }
  unsigned int getScreenWidth() override { return m_width; }
  void setFont(const std::string&) override {}
  void setTitle(const std::string& title) override { m_title = title; }
  void setWindowPosition(int x, int y) override {
    m_windowXPosition = x;
    m_windowYPosition = y;
  }

 private:
  void getImage(vpImage<vpRGBa>& I) override;
  void attach(unsigned int width, unsigned int height, int x, int y, const std::string& title);
  template <class Draw>
  void draw(const Draw& fn, const vpColor& color);
  template <class Source>
  void copyFrom(const vpImage<Source>& I, unsigned int top, unsigned int left, unsigned int height,
                unsigned int width);

  vpImage<unsigned char>* grey_ = nullptr;
  vpImage<vpRGBa>* colour_ = nullptr;
};

}  // namespace deformservo::visp
