#include <iostream>

#include <visp3/core/vpDisplay.h>
#include <visp3/core/vpImagePoint.h>
#include <visp3/visual_features/vpFeatureException.h>

#include <deformservo/core/check.hpp>
#include <deformservo/features/geometry.hpp>
#include <deformservo/visp/deformation_feature.hpp>

namespace deformservo::visp {

namespace {
// Flags of vpBasicFeature: which inputs of the interaction matrix have been given.
constexpr unsigned int kPixelsFlag = 0;
constexpr unsigned int kJacobianFlag = 1;
constexpr unsigned int kParameterCount = 2;
constexpr unsigned int kCrossSize = 8;  // px, size of the marker crosses drawn by display()
}  // namespace

vpMatrix toVpMatrix(const Eigen::Ref<const Eigen::MatrixXd>& m) {
  vpMatrix out(static_cast<unsigned int>(m.rows()), static_cast<unsigned int>(m.cols()));
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      out[static_cast<unsigned int>(r)][static_cast<unsigned int>(c)] = m(r, c);
    }
  }
  return out;
}

VecX toEigen(const vpColVector& v) {
  VecX out(static_cast<Eigen::Index>(v.size()));
  for (unsigned int i = 0; i < v.size(); ++i) out(static_cast<Eigen::Index>(i)) = v[i];
  return out;
}

DeformationFeature::DeformationFeature(const Feature& core, std::vector<int> ids, std::string kind)
    : core_(core.clone()), ids_(std::move(ids)), kind_(std::move(kind)) {
  for (std::size_t i = 0; i < ids_.size(); ++i) {
    if (ids_[i] < 0) fail(vpFeatureException::badInitializationError, "marker ids must be >= 0");
    for (std::size_t j = 0; j < i; ++j) {
      if (ids_[i] == ids_[j]) {
        fail(vpFeatureException::badInitializationError, "marker ids must be distinct");
      }
    }
  }
  dim_s = static_cast<unsigned int>(core_->dimension());
  s.resize(dim_s);
  nbParameters = kParameterCount;
  flags = new bool[nbParameters];
  init();
}

DeformationFeature::DeformationFeature(const DeformationFeature& other)
    : vpBasicFeature(other),
      core_(other.core_->clone()),
      ids_(other.ids_),
      kind_(other.kind_),
      pixels_(other.pixels_),
      y_(other.y_),
      dyds_(other.dyds_),
      Js_(other.Js_) {
  // A copy belongs to whoever made it, even a copy of a desired feature that vpServo owns.
  deallocate = vpBasicFeature::user;
}

DeformationFeature& DeformationFeature::operator=(const DeformationFeature& other) {
  if (this != &other) {
    const vpBasicFeatureDeallocatorType owner = deallocate;  // assignment keeps the owner
    vpBasicFeature::operator=(other);
    deallocate = owner;
    core_ = other.core_->clone();
    ids_ = other.ids_;
    kind_ = other.kind_;
    pixels_ = other.pixels_;
    y_ = other.y_;
    dyds_ = other.dyds_;
    Js_ = other.Js_;
  }
  return *this;
}

void DeformationFeature::fail(int code, const std::string& what) const {
  throw vpFeatureException(code, name() + ": " + what);
}

std::string DeformationFeature::name() const {
  std::string n = kind_ + "(";
  for (std::size_t i = 0; i < ids_.size(); ++i) n += (i ? "," : "") + std::to_string(ids_[i]);
  const std::string q = qualifier();
  if (!q.empty()) n += "," + q;
  return n + ")";
}

void DeformationFeature::init() {
  const Eigen::Index m = static_cast<Eigen::Index>(ids_.size());
  pixels_ = VecX::Zero(2 * m);
  y_ = LocalValue::Zero(core_->dimension());
  dyds_ = LocalJacobian::Zero(core_->dimension(), 2 * m);
  Js_.resize(2 * m, 0);
  for (unsigned int i = 0; i < dim_s; ++i) s[i] = 0.0;
  resetFlags();
}

void DeformationFeature::setPixels(const Eigen::Ref<const VecX>& pixels) {
  if (pixels.size() != pixels_.size()) {
    fail(vpFeatureException::sizeMismatchError,
         describe("expected ", pixels_.size(), " pixel coordinates, got ", pixels.size()));
  }
  if (!pixels.allFinite()) fail(vpFeatureException::badInitializationError, "non-finite pixel");
  pixels_ = pixels;
  core_->evaluate(pixels_, y_, &dyds_);
  for (unsigned int i = 0; i < dim_s; ++i) s[i] = y_(static_cast<Eigen::Index>(i));
  flags[kPixelsFlag] = true;
}

void DeformationFeature::setPointJacobian(const Eigen::Ref<const Eigen::MatrixXd>& Js) {
  if (Js.rows() != pixels_.size() || (Js.cols() != 3 && Js.cols() != 6)) {
    fail(vpFeatureException::sizeMismatchError,
         describe("point Jacobian must be ", pixels_.size(), " x 3 or ", pixels_.size(),
                  " x 6, got ", Js.rows(), " x ", Js.cols()));
  }
  if (!Js.allFinite()) fail(vpFeatureException::badInitializationError, "non-finite J-hat_s");
  Js_ = Js;
  flags[kJacobianFlag] = true;
}

void DeformationFeature::buildFrom(const Eigen::Ref<const VecX>& s_all) {
  const Eigen::Index k2 = s_all.size();
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1> local(pixels_.size());
  for (std::size_t i = 0; i < ids_.size(); ++i) {
    if (2 * ids_[i] + 1 >= k2) {
      fail(vpFeatureException::sizeMismatchError,
           describe("reads marker ", ids_[i], " but s has ", k2, " entries (2k)"));
    }
    local.segment<2>(2 * static_cast<Eigen::Index>(i)) = s_all.segment<2>(2 * ids_[i]);
  }
  setPixels(local);
}

void DeformationFeature::buildFrom(const Eigen::Ref<const VecX>& s_all,
                                   const Eigen::Ref<const Eigen::MatrixXd>& Js) {
  if (Js.rows() != s_all.size()) {
    fail(vpFeatureException::sizeMismatchError,
         describe("s has ", s_all.size(), " entries but J-hat_s has ", Js.rows(), " rows"));
  }
  buildFrom(s_all);
  MarkerJacobian local(pixels_.size(), Js.cols());
  if (Js.cols() != 3 && Js.cols() != 6) {
    fail(vpFeatureException::sizeMismatchError,
         describe("J-hat_s must have 3 or 6 columns, got ", Js.cols()));
  }
  for (std::size_t i = 0; i < ids_.size(); ++i) {
    local.middleRows<2>(2 * static_cast<Eigen::Index>(i)) = Js.middleRows<2>(2 * ids_[i]);
  }
  setPointJacobian(local);
}

vpMatrix DeformationFeature::interaction(unsigned int select) {
  if (!flags[kPixelsFlag]) {
    fail(vpFeatureException::notInitializedError,
         "interaction matrix requested before the pixels were set (buildFrom)");
  }
  if (!flags[kJacobianFlag]) {
    fail(vpFeatureException::notInitializedError,
         "interaction matrix requested without a point Jacobian (setPointJacobian or "
         "buildFrom(s, Js)); a desired feature made by vpServo has none: use "
         "vpServo::CURRENT");
  }
  vpMatrix L(0, 6);
  vpMatrix row(1, 6);
  for (unsigned int r = 0; r < dim_s; ++r) {
    if ((FEATURE_LINE[r] & select) == 0) continue;
    const auto rr = static_cast<Eigen::Index>(r);
    for (Eigen::Index c = 0; c < 6; ++c) {
      row[0][static_cast<unsigned int>(c)] =
          c < Js_.cols() ? dyds_.row(rr).dot(Js_.col(c)) : 0.0;  // eq 19: dy/ds * J-hat_s
    }
    L.stack(row);
  }
  return L;
}

vpColVector DeformationFeature::error(const vpBasicFeature& s_star, unsigned int select) {
  const auto* other = dynamic_cast<const DeformationFeature*>(&s_star);
  if (other == nullptr || other->kind_ != kind_ || other->dim_s != dim_s ||
      other->qualifier() != qualifier()) {
    fail(vpFeatureException::badErrorVectorError,
         "the desired feature must be of the same kind (same class, angle reference or sign)");
  }
  vpColVector e(0);
  vpColVector line(1);
  for (unsigned int r = 0; r < dim_s; ++r) {
    if ((FEATURE_LINE[r] & select) == 0) continue;
    const double d = s[r] - (*other)[r];
    line[0] = isAngle(r) ? wrapAngle(d) : d;
    e.stack(line);
  }
  return e;
}

void DeformationFeature::print(unsigned int select) const {
  const std::vector<std::string> names = coordinateNames();
  std::cout << name() << ":";
  for (unsigned int r = 0; r < dim_s; ++r) {
    if ((FEATURE_LINE[r] & select) == 0) continue;
    std::cout << " " << names[r] << "=" << s[r];
  }
  std::cout << std::endl;
}

template <class Pixel>
void DeformationFeature::draw(const vpImage<Pixel>& I, const vpColor& color,
                              unsigned int thickness) const {
  const Eigen::Index m = static_cast<Eigen::Index>(ids_.size());
  auto at = [&](Eigen::Index i) {  // vpImagePoint is (row i = v, column j = u)
    return vpImagePoint(pixels_(2 * i + 1), pixels_(2 * i));
  };
  for (Eigen::Index i = 0; i + 1 < m; ++i)
    vpDisplay::displayLine(I, at(i), at(i + 1), color, thickness);
  for (Eigen::Index i = 0; i < m; ++i)
    vpDisplay::displayCross(I, at(i), kCrossSize, color, thickness);
}

void DeformationFeature::display(const vpCameraParameters&, const vpImage<unsigned char>& I,
                                 const vpColor& color, unsigned int thickness) const {
  draw(I, color, thickness);
}

void DeformationFeature::display(const vpCameraParameters&, const vpImage<vpRGBa>& I,
                                 const vpColor& color, unsigned int thickness) const {
  draw(I, color, thickness);
}

}  // namespace deformservo::visp
