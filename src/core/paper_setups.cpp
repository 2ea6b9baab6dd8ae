#include <deformservo/core/check.hpp>
#include <deformservo/features/registry.hpp>
#include <deformservo/servo/paper_setups.hpp>

namespace deformservo {

VecX paperSaturationBounds(const FeatureStack& features) {
  VecX alpha(features.dimension());
  for (int j = 0; j < features.featureCount(); ++j) {
    const Feature& f = features.feature(j);
    const std::vector<double>& bound = findFeature(f.type()).saturation;
    for (int r = 0; r < f.dimension(); ++r)
      alpha(features.row(j) + r) = bound[static_cast<std::size_t>(r)];
  }
  return alpha;
}

FlowServoConfig paperFlowConfig(const FeatureStack& features, LawKind law) {
  const int h = features.dimension();
  const bool point_task =
      features.featureCount() == 1 && std::string(features.feature(0).type()) == "point";
  FlowServoConfig c;
  c.law = law;
  c.dynamic.potential.Ky = 3.0;
  c.dynamic.potential.alpha = paperSaturationBounds(features);
  c.dynamic.D = (point_task ? 5.0 : 10.0) * MatX::Identity(h, h);
  c.stat.lambda = 0.4;
  c.small_val = point_task ? 1.0 : 5e-3;
  c.duration = 60.0;
  return c;
}

AdaptiveServoConfig paperAdaptiveConfig() {
  AdaptiveServoConfig c;
  // Fig 16's six x(t_j) relative to their mean: a few centimetres in every direction.
  const Vec3 mean(0.4897, 0.1552, -0.1445);
  for (const Vec3& xj :
       {Vec3(0.562, 0.187, -0.191), Vec3(0.504, 0.073, -0.157), Vec3(0.438, 0.087, -0.103),
        Vec3(0.463, 0.166, -0.147), Vec3(0.513, 0.238, -0.135), Vec3(0.458, 0.180, -0.134)}) {
    c.sample_offsets.push_back(0.5 * (xj - mean));
  }
  c.small_val = 1.0;
  // theta-hat(0) = i (Algorithm 2) with "small arbitrary values" (section 5.4): 0.1 for G C and
  // a, and 0.1 / 320 for g3^T C, which multiplies pixel coordinates of a few hundred in A-hat
  // (eq 52). A-hat(0) is then small, and v(0) close to zero, as in Fig 22.
  c.controller.theta0 = VecX::Constant(kParamsPerPoint, 0.1);
  c.controller.theta0.segment<3>(6).setConstant(0.1 / 320.0);
  return c;
}

}  // namespace deformservo
