#include <stdexcept>

#include <deformservo/core/check.hpp>
#include <deformservo/visp/features.hpp>

namespace deformservo::visp {

// Each core feature reads local markers 0..m-1 of the feature's own pixel vector.

FeatureMarkerPoint::FeatureMarkerPoint(int marker)
    : DeformationFeature(PointFeature(0), {marker}, "marker_point") {}

void FeatureMarkerPoint::buildFrom(double u, double v) { setPixels(Vec2(u, v)); }

void FeatureMarkerPoint::buildFrom(const vpImagePoint& ip) { buildFrom(ip.get_u(), ip.get_v()); }

FeatureLineAngle::FeatureLineAngle(int a, int b, AngleReference ref)
    : DeformationFeature(LineAngleFeature(0, 1, ref), {a, b}, "line_angle"), ref_(ref) {}

void FeatureLineAngle::buildFrom(double u_a, double v_a, double u_b, double v_b) {
  setPixels(Eigen::Vector4d(u_a, v_a, u_b, v_b));
}

void FeatureLineAngle::buildFrom(const vpImagePoint& a, const vpImagePoint& b) {
  buildFrom(a.get_u(), a.get_v(), b.get_u(), b.get_v());
}

std::string FeatureLineAngle::qualifier() const {
  return ref_ == AngleReference::kVertical ? "vertical" : "horizontal";
}

FeatureCurvature::FeatureCurvature(int m1, int m2, int m3, CurvatureSign sign)
    : DeformationFeature(CurvatureFeature(0, 1, 2, sign), {m1, m2, m3}, "curvature"), sign_(sign) {}

void FeatureCurvature::buildFrom(double u1, double v1, double u2, double v2, double u3, double v3) {
  Eigen::Matrix<double, 6, 1> p;
  p << u1, v1, u2, v2, u3, v3;
  setPixels(p);
}

void FeatureCurvature::buildFrom(const vpImagePoint& s1, const vpImagePoint& s2,
                                 const vpImagePoint& s3) {
  buildFrom(s1.get_u(), s1.get_v(), s2.get_u(), s2.get_v(), s3.get_u(), s3.get_v());
}

std::string FeatureCurvature::qualifier() const {
  return sign_ == CurvatureSign::kSigned ? "signed" : "unsigned";
}

}  // namespace deformservo::visp

namespace deformservo::visp {

std::vector<std::unique_ptr<DeformationFeature>> makeVispFeatures(const FeatureStack& stack) {
  std::vector<std::unique_ptr<DeformationFeature>> out;
  for (int j = 0; j < stack.featureCount(); ++j) {
    const Feature& f = stack.feature(j);
    const std::vector<int>& ids = f.markers();
    if (dynamic_cast<const PointFeature*>(&f) != nullptr) {
      out.push_back(std::make_unique<FeatureMarkerPoint>(ids[0]));
    } else if (const auto* a = dynamic_cast<const LineAngleFeature*>(&f)) {
      out.push_back(std::make_unique<FeatureLineAngle>(ids[0], ids[1], a->reference()));
    } else if (const auto* c = dynamic_cast<const CurvatureFeature*>(&f)) {
      out.push_back(std::make_unique<FeatureCurvature>(ids[0], ids[1], ids[2], c->sign()));
    } else {
      throw std::invalid_argument(
          describe("makeVispFeatures: no ViSP feature for ", f.name(), " (feature ", j, ")"));
    }
  }
  return out;
}

}  // namespace deformservo::visp
