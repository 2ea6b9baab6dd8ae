#pragma once
// The gains of section 6 as ready configurations, so that tests, examples and the default run
// use the paper's numbers from one place.

#include <memory>
#include <string>

#include <deformservo/estimation/affine_estimator.hpp>
#include <deformservo/estimation/broyden.hpp>
#include <deformservo/estimation/flow_estimator.hpp>
#include <deformservo/servo/loops.hpp>

namespace deformservo {

/// alpha of eq 69 per feature row: 0.25 for curvature, 0.15 rad for angles (sec 6.3), 20 px
/// for points (sec 6.5).
VecX paperSaturationBounds(const FeatureStack& features);

/// Algorithm 1 with the gains of section 6.3 (K_y = 3, D = 10 I) for `law`; with the gains of
/// section 6.5 (D = 5 I, lambda = 0.4) when the stack is a single point feature.
FlowServoConfig paperFlowConfig(const FeatureStack& features, LawKind law);

/// Algorithm 2 with the gains of section 6.4 and six offline sample offsets spread like Fig 16.
AdaptiveServoConfig paperAdaptiveConfig();

}  // namespace deformservo
