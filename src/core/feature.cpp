#include <stdexcept>
#include <utility>

#include <deformservo/core/check.hpp>
#include <deformservo/features/feature.hpp>

namespace deformservo {

namespace {
const char* referenceName(AngleReference ref) {
  return ref == AngleReference::kVertical ? "vertical" : "horizontal";
}
}  // namespace

PointFeature::PointFeature(int marker) : markers_{marker} {
  DS_REQUIRE(marker >= 0, "PointFeature", describe("marker id must be >= 0, got ", marker));
}

std::string PointFeature::name() const { return describe("point(", markers_[0], ")"); }

std::string PointFeature::coordinateName(int r) const {
  return describe(r == 0 ? "u(" : "v(", markers_[0], ")");
}

void PointFeature::evaluate(const Eigen::Ref<const VecX>& s, LocalValue& y,
                            LocalJacobian* jac) const {
  y = s.segment<2>(2 * markers_[0]);
  if (jac != nullptr) jac->setIdentity(2, 2);
}

LineAngleFeature::LineAngleFeature(int a, int b, AngleReference ref) : markers_{a, b}, ref_(ref) {
  DS_REQUIRE(a >= 0 && b >= 0 && a != b, "LineAngleFeature",
             describe("needs two distinct marker ids >= 0, got ", a, " and ", b));
}

std::string LineAngleFeature::name() const {
  return describe("angle(", markers_[0], ",", markers_[1], ",", referenceName(ref_), ")");
}

std::vector<std::string> LineAngleFeature::options() const { return {referenceName(ref_)}; }

std::string LineAngleFeature::coordinateName(int) const {
  return describe("theta(", markers_[0], ",", markers_[1], ")");
}

void LineAngleFeature::evaluate(const Eigen::Ref<const VecX>& s, LocalValue& y,
                                LocalJacobian* jac) const {
  y.resize(1);
  Eigen::Matrix<double, 1, 4> g;
  y(0) = lineAngle(s.segment<2>(2 * markers_[0]), s.segment<2>(2 * markers_[1]), ref_,
                   jac != nullptr ? &g : nullptr);
  if (jac != nullptr) *jac = g;
}

CurvatureFeature::CurvatureFeature(int m1, int m2, int m3, CurvatureSign sign)
    : markers_{m1, m2, m3}, sign_(sign) {
  DS_REQUIRE(m1 >= 0 && m2 >= 0 && m3 >= 0 && m1 != m2 && m2 != m3 && m1 != m3, "CurvatureFeature",
             describe("needs three distinct marker ids >= 0, got ", m1, ", ", m2, ", ", m3));
}

std::string CurvatureFeature::name() const {
  return describe(sign_ == CurvatureSign::kSigned ? "signed_curvature(" : "curvature(", markers_[0],
                  ",", markers_[1], ",", markers_[2], ")");
}

std::vector<std::string> CurvatureFeature::options() const {
  return {sign_ == CurvatureSign::kSigned ? "signed" : "unsigned"};
}

std::string CurvatureFeature::coordinateName(int) const {
  return describe("kappa(", markers_[0], ",", markers_[1], ",", markers_[2], ")");
}

void CurvatureFeature::evaluate(const Eigen::Ref<const VecX>& s, LocalValue& y,
                                LocalJacobian* jac) const {
  y.resize(1);
  Eigen::Matrix<double, 1, 6> g;
  y(0) = curvature(s.segment<2>(2 * markers_[0]), s.segment<2>(2 * markers_[1]),
                   s.segment<2>(2 * markers_[2]), sign_, jac != nullptr ? &g : nullptr);
  if (jac != nullptr) *jac = g;
}

FeatureStack::FeatureStack(int marker_count) : k_(marker_count) {
  DS_REQUIRE(marker_count > 0, "FeatureStack",
             describe("marker count must be positive, got ", marker_count));
}

FeatureStack::FeatureStack(const FeatureStack& other)
    : k_(other.k_), h_(other.h_), rows_(other.rows_), angle_(other.angle_) {
  features_.reserve(other.features_.size());
  for (const auto& f : other.features_) features_.push_back(f->clone());
}

FeatureStack& FeatureStack::operator=(const FeatureStack& other) {
  if (this != &other) {
    FeatureStack copy(other);
    *this = std::move(copy);
  }
  return *this;
}

FeatureStack& FeatureStack::add(std::unique_ptr<Feature> f) {
  DS_REQUIRE(f != nullptr, "FeatureStack::add", "null feature");
  for (int id : f->markers()) {
    DS_REQUIRE(id >= 0 && id < k_, "FeatureStack::add",
               describe(f->name(), " reads marker ", id, " but the stack has markers 0..", k_ - 1));
  }
  rows_.push_back(h_);
  for (int r = 0; r < f->dimension(); ++r) angle_.push_back(f->isAngle(r) ? 1 : 0);
  h_ += f->dimension();
  features_.push_back(std::move(f));
  return *this;
}

void FeatureStack::checkSize(Eigen::Index s_size, const char* where) const {
  DS_REQUIRE(s_size == 2 * k_, where,
             describe("s has ", s_size, " entries, expected 2k = ", 2 * k_));
}

void FeatureStack::value(const Eigen::Ref<const VecX>& s, Eigen::Ref<VecX> y) const {
  checkSize(s.size(), "FeatureStack::value");
  DS_REQUIRE(y.size() == h_, "FeatureStack::value", describe("y must have h = ", h_, " entries"));
  LocalValue v;
  for (std::size_t j = 0; j < features_.size(); ++j) {
    features_[j]->evaluate(s, v, nullptr);
    y.segment(rows_[j], v.size()) = v;
  }
}

VecX FeatureStack::value(const Eigen::Ref<const VecX>& s) const {
  VecX y(h_);
  value(s, y);
  return y;
}

void FeatureStack::error(const Eigen::Ref<const VecX>& y, const Eigen::Ref<const VecX>& y_star,
                         Eigen::Ref<VecX> dy) const {
  DS_REQUIRE(y.size() == h_ && y_star.size() == h_ && dy.size() == h_, "FeatureStack::error",
             describe("y, y* and dy must have h = ", h_, " entries, got ", y.size(), ", ",
                      y_star.size(), ", ", dy.size()));
  for (int r = 0; r < h_; ++r) {
    const double d = y(r) - y_star(r);
    dy(r) = angle_[r] != 0 ? wrapAngle(d) : d;
  }
}

void FeatureStack::dyds(const Eigen::Ref<const VecX>& s, Eigen::Ref<MatX> out) const {
  checkSize(s.size(), "FeatureStack::dyds");
  DS_REQUIRE(out.rows() == h_ && out.cols() == 2 * k_, "FeatureStack::dyds",
             describe("out must be h x 2k = ", h_, " x ", 2 * k_));
  out.setZero();
  LocalValue v;
  LocalJacobian jac;
  for (std::size_t j = 0; j < features_.size(); ++j) {
    features_[j]->evaluate(s, v, &jac);
    const auto& ids = features_[j]->markers();
    for (std::size_t m = 0; m < ids.size(); ++m) {
      out.block(rows_[j], 2 * ids[m], jac.rows(), 2) = jac.middleCols(2 * m, 2);
    }
  }
}

MatX FeatureStack::dyds(const Eigen::Ref<const VecX>& s) const {
  MatX out(h_, 2 * k_);
  dyds(s, out);
  return out;
}

void FeatureStack::evaluate(const Eigen::Ref<const VecX>& s,
                            const Eigen::Ref<const PointJacobian>& Js, Eigen::Ref<VecX> y,
                            Eigen::Ref<DeformationJacobian> J) const {
  checkSize(s.size(), "FeatureStack::evaluate");
  DS_REQUIRE(Js.rows() == 2 * k_ && y.size() == h_ && J.rows() == h_, "FeatureStack::evaluate",
             describe("expected Js 2k x 3 = ", 2 * k_, " x 3, y of ", h_, " and J of ", h_,
                      " x 3; got Js ", Js.rows(), " rows, y ", y.size(), ", J ", J.rows()));
  LocalValue v;
  LocalJacobian jac;
  for (std::size_t j = 0; j < features_.size(); ++j) {
    features_[j]->evaluate(s, v, &jac);
    const int r = rows_[j];
    const int hj = static_cast<int>(v.size());
    y.segment(r, hj) = v;
    const auto& ids = features_[j]->markers();
    for (int q = 0; q < hj; ++q) {
      Eigen::Matrix<double, 1, kDof> row = Eigen::Matrix<double, 1, kDof>::Zero();
      for (std::size_t m = 0; m < ids.size(); ++m) {
        row +=
            jac.block<1, 2>(q, 2 * static_cast<Eigen::Index>(m)) * Js.block<2, kDof>(2 * ids[m], 0);
      }
      J.row(r + q) = row;
    }
  }
}

void FeatureStack::flow(const Eigen::Ref<const VecX>& s, const Eigen::Ref<const VecX>& sdot,
                        Eigen::Ref<VecX> ydot) const {
  checkSize(s.size(), "FeatureStack::flow");
  checkSize(sdot.size(), "FeatureStack::flow");
  DS_REQUIRE(ydot.size() == h_, "FeatureStack::flow",
             describe("ydot must have h = ", h_, " entries"));
  LocalValue v;
  LocalJacobian jac;
  for (std::size_t j = 0; j < features_.size(); ++j) {
    features_[j]->evaluate(s, v, &jac);
    const auto& ids = features_[j]->markers();
    for (Eigen::Index q = 0; q < v.size(); ++q) {
      double d = 0.0;
      for (std::size_t m = 0; m < ids.size(); ++m) {
        d += jac.block<1, 2>(q, 2 * static_cast<Eigen::Index>(m))
                 .dot(sdot.segment<2>(2 * ids[m]).transpose());
      }
      ydot(rows_[j] + q) = d;
    }
  }
}

namespace {
/// Feature j and its local row holding row r of y (a linear search: not for the control tick).
std::pair<const Feature*, int> featureOfRow(const std::vector<std::unique_ptr<Feature>>& features,
                                            const std::vector<int>& rows, int r) {
  for (std::size_t j = features.size(); j-- > 0;) {
    if (r >= rows[j] && r < rows[j] + features[j]->dimension()) {
      return {features[j].get(), r - rows[j]};
    }
  }
  throw std::out_of_range(describe("FeatureStack: row ", r, " is outside y"));
}
}  // namespace

std::string FeatureStack::coordinateName(int r) const {
  const auto [f, q] = featureOfRow(features_, rows_, r);
  return f->coordinateName(q);
}

const char* FeatureStack::unit(int r) const {
  const auto [f, q] = featureOfRow(features_, rows_, r);
  return f->unit(q);
}

}  // namespace deformservo
