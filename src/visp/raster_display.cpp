#include <algorithm>
#include <cmath>

#include <visp3/core/vpDisplayException.h>
#include <visp3/core/vpImageDraw.h>
#include <visp3/core/vpRect.h>

#include <deformservo/visp/raster_display.hpp>

namespace deformservo::visp {

namespace {

unsigned char luminance(const vpRGBa& c) {
  const double y = 0.299 * c.R + 0.587 * c.G + 0.114 * c.B;
  return static_cast<unsigned char>(std::clamp(std::lround(y), 0L, 255L));
}

vpRGBa toPixel(unsigned char g, const vpRGBa*) { return vpRGBa(g, g, g, vpRGBa::alpha_default); }
vpRGBa toPixel(const vpRGBa& c, const vpRGBa*) { return c; }
unsigned char toPixel(unsigned char g, const unsigned char*) { return g; }
unsigned char toPixel(const vpRGBa& c, const unsigned char*) { return luminance(c); }

}  // namespace

RasterDisplay::~RasterDisplay() { closeDisplay(); }

void RasterDisplay::attach(unsigned int width, unsigned int height, int x, int y,
                           const std::string& title) {
  m_width = width;
  m_height = height;
  m_windowXPosition = x;
  m_windowYPosition = y;
  m_title = title;
  m_scale = 1;
  m_displayHasBeenInitialized = true;
}

void RasterDisplay::init(vpImage<unsigned char>& I, int x, int y, const std::string& title) {
  closeDisplay();
  grey_ = &I;
  I.display = this;
  attach(I.getWidth(), I.getHeight(), x, y, title);
}

void RasterDisplay::init(vpImage<vpRGBa>& I, int x, int y, const std::string& title) {
  closeDisplay();
  colour_ = &I;
  I.display = this;
  attach(I.getWidth(), I.getHeight(), x, y, title);
}

void RasterDisplay::init(unsigned int, unsigned int, int, int, const std::string&) {
  throw vpDisplayException(vpDisplayException::notInitializedError,
                           "RasterDisplay draws into an image: use init(vpImage&)");
}

void RasterDisplay::closeDisplay() {
  if (grey_ != nullptr && grey_->display == this) grey_->display = nullptr;
  if (colour_ != nullptr && colour_->display == this) colour_->display = nullptr;
  grey_ = nullptr;
  colour_ = nullptr;
  m_displayHasBeenInitialized = false;
}

template <class Draw>
void RasterDisplay::draw(const Draw& fn, const vpColor& color) {
  if (grey_ != nullptr) {
    fn(*grey_, luminance(color));
  } else if (colour_ != nullptr) {
    fn(*colour_, color);
  }
}

template <class Source>
void RasterDisplay::copyFrom(const vpImage<Source>& I, unsigned int top, unsigned int left,
                             unsigned int height, unsigned int width) {
  auto copy = [&](auto& dst) {
    if (static_cast<const void*>(&dst) == static_cast<const void*>(&I)) return;
    const unsigned int bottom = std::min({top + height, I.getHeight(), dst.getHeight()});
    const unsigned int right = std::min({left + width, I.getWidth(), dst.getWidth()});
    for (unsigned int r = top; r < bottom; ++r) {
      for (unsigned int c = left; c < right; ++c) dst[r][c] = toPixel(I[r][c], dst.bitmap);
    }
  };
  if (grey_ != nullptr) copy(*grey_);
  if (colour_ != nullptr) copy(*colour_);
}

void RasterDisplay::clearDisplay(const vpColor& color) {
  if (grey_ != nullptr) *grey_ = luminance(color);
  if (colour_ != nullptr) *colour_ = vpRGBa(color.R, color.G, color.B, color.A);
}

void RasterDisplay::displayArrow(const vpImagePoint& ip1, const vpImagePoint& ip2,
                                 const vpColor& color, unsigned int w, unsigned int h,
                                 unsigned int thickness) {
  draw([&](auto& I, auto c) { vpImageDraw::drawArrow(I, ip1, ip2, c, w, h, thickness); }, color);
}

void RasterDisplay::displayCharString(const vpImagePoint&, const char*, const vpColor&) {}

void RasterDisplay::displayCircle(const vpImagePoint& center, unsigned int radius,
                                  const vpColor& color, bool fill, unsigned int thickness) {
  (void)fill;  // vpImageDraw has no filled circle: drawn as an outline
  draw([&](auto& I, auto c) { vpImageDraw::drawCircle(I, center, radius, c, thickness); }, color);
}

void RasterDisplay::displayCross(const vpImagePoint& ip, unsigned int size, const vpColor& color,
                                 unsigned int thickness) {
  draw([&](auto& I, auto c) { vpImageDraw::drawCross(I, ip, size, c, thickness); }, color);
}

void RasterDisplay::displayDotLine(const vpImagePoint& ip1, const vpImagePoint& ip2,
                                   const vpColor& color, unsigned int thickness) {
  draw([&](auto& I, auto c) { vpImageDraw::drawDottedLine(I, ip1, ip2, c, thickness); }, color);
}

void RasterDisplay::displayLine(const vpImagePoint& ip1, const vpImagePoint& ip2,
                                const vpColor& color, unsigned int thickness) {
  draw([&](auto& I, auto c) { vpImageDraw::drawLine(I, ip1, ip2, c, thickness); }, color);
}

void RasterDisplay::displayImage(const vpImage<unsigned char>& I) {
  copyFrom(I, 0, 0, I.getHeight(), I.getWidth());
}

void RasterDisplay::displayImage(const vpImage<vpRGBa>& I) {
  copyFrom(I, 0, 0, I.getHeight(), I.getWidth());
}

void RasterDisplay::displayImageROI(const vpImage<unsigned char>& I, const vpImagePoint& iP,
                                    unsigned int width, unsigned int height) {
  copyFrom(I, static_cast<unsigned int>(std::max(0.0, iP.get_i())),
           static_cast<unsigned int>(std::max(0.0, iP.get_j())), height, width);
}

void RasterDisplay::displayImageROI(const vpImage<vpRGBa>& I, const vpImagePoint& iP,
                                    unsigned int width, unsigned int height) {
  copyFrom(I, static_cast<unsigned int>(std::max(0.0, iP.get_i())),
           static_cast<unsigned int>(std::max(0.0, iP.get_j())), height, width);
}

void RasterDisplay::displayPoint(const vpImagePoint& ip, const vpColor& color,
                                 unsigned int thickness) {
  draw([&](auto& I, auto c) { vpImageDraw::drawPoint(I, ip, c, thickness); }, color);
}

void RasterDisplay::displayRectangle(const vpImagePoint& topLeft, unsigned int width,
                                     unsigned int height, const vpColor& color, bool fill,
                                     unsigned int thickness) {
  displayRectangle(vpRect(topLeft, width, height), color, fill, thickness);
}

void RasterDisplay::displayRectangle(const vpImagePoint& topLeft, const vpImagePoint& bottomRight,
                                     const vpColor& color, bool fill, unsigned int thickness) {
  displayRectangle(vpRect(topLeft, bottomRight), color, fill, thickness);
}

void RasterDisplay::displayRectangle(const vpRect& rectangle, const vpColor& color, bool fill,
                                     unsigned int thickness) {
  draw([&](auto& I, auto c) { vpImageDraw::drawRectangle(I, rectangle, c, fill, thickness); },
       color);
}

void RasterDisplay::getImage(vpImage<vpRGBa>& I) {
  if (colour_ != nullptr) {
    I.resize(colour_->getHeight(), colour_->getWidth());
    for (unsigned int r = 0; r < I.getHeight(); ++r) {
      for (unsigned int c = 0; c < I.getWidth(); ++c) I[r][c] = (*colour_)[r][c];
    }
  } else if (grey_ != nullptr) {
    I.resize(grey_->getHeight(), grey_->getWidth());
    for (unsigned int r = 0; r < I.getHeight(); ++r) {
      for (unsigned int c = 0; c < I.getWidth(); ++c) I[r][c] = toPixel((*grey_)[r][c], I.bitmap);
    }
  }
}

}  // namespace deformservo::visp
