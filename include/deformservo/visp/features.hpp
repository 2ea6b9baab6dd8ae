#pragma once
// The three deformation features as ViSP visual features, and their construction from a core
// FeatureStack.

#include <memory>
#include <vector>

#include <deformservo/features/feature.hpp>
#include <deformservo/visp/feature_curvature.hpp>
#include <deformservo/visp/feature_line_angle.hpp>
#include <deformservo/visp/feature_marker_point.hpp>

namespace deformservo::visp {

/// One ViSP feature per core feature of `stack`, in order, with the same markers, angle
/// reference and curvature sign, so that stacking their states gives stack.value(s). Throws
/// std::invalid_argument for a core feature of another kind.
std::vector<std::unique_ptr<DeformationFeature>> makeVispFeatures(const FeatureStack& stack);

}  // namespace deformservo::visp
