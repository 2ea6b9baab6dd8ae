#include <deformservo/features/registry.hpp>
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

namespace {

// f's type over local markers 0..m-1, from the registry: the one place that builds features.
std::unique_ptr<Feature> localCore(const Feature& f) {
  std::vector<int> local(f.markers().size());
  for (std::size_t i = 0; i < local.size(); ++i) local[i] = static_cast<int>(i);
  return findFeature(f.type()).make(local, f.options());
}

}  // namespace

RegisteredFeature::RegisteredFeature(const Feature& f)
    : DeformationFeature(*localCore(f), f.markers(), f.type()), options_(f.options()) {}

std::vector<std::string> RegisteredFeature::coordinateNames() const {
  std::vector<std::string> names;
  for (int r = 0; r < coreFeature().dimension(); ++r) {
    const std::string n = coreFeature().coordinateName(r);  // e.g. "theta(0,1)"
    names.push_back(n.substr(0, n.find('(')));
  }
  return names;
}

std::string RegisteredFeature::qualifier() const {
  std::string q;
  for (const std::string& o : options_) q += (q.empty() ? "" : ",") + o;
  return q;
}

std::vector<std::unique_ptr<DeformationFeature>> makeVispFeatures(const FeatureStack& stack) {
  std::vector<std::unique_ptr<DeformationFeature>> out;
  for (int j = 0; j < stack.featureCount(); ++j)
    out.push_back(std::make_unique<RegisteredFeature>(stack.feature(j)));
  return out;
}

}  // namespace deformservo::visp
