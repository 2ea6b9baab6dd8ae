#pragma once
// The deformation features as ViSP visual features: the three typed classes, any registered
// core feature type, and their construction from a core FeatureStack.

#include <memory>
#include <string>
#include <vector>

#include <deformservo/features/feature.hpp>
#include <deformservo/visp/feature_curvature.hpp>
#include <deformservo/visp/feature_line_angle.hpp>
#include <deformservo/visp/feature_marker_point.hpp>

namespace deformservo::visp {

/// Any feature type of the core registry (features/registry.hpp) as a ViSP feature: the core
/// feature `f` (over stacked marker ids) rebuilt by its registry entry over local markers
/// 0..m-1 with f.options(). name() is f's type with the ids and options, e.g.
/// "angle(0,2,vertical)"; print() names the rows after the core's coordinate names ("u",
/// "theta", "kappa"). A new core type needs nothing here; the typed classes above add typed
/// buildFrom overloads for hand-written ViSP code.
class RegisteredFeature final : public DeformationFeature {
 public:
  /// Throws std::invalid_argument when f's type is not registered.
  explicit RegisteredFeature(const Feature& f);
  RegisteredFeature* duplicate() const override { return new RegisteredFeature(*this); }

 protected:
  std::vector<std::string> coordinateNames() const override;
  std::string qualifier() const override;

 private:
  std::vector<std::string> options_;
};

/// One RegisteredFeature per core feature of `stack`, in order, with the same markers and
/// options, so that stacking their states gives stack.value(s).
std::vector<std::unique_ptr<DeformationFeature>> makeVispFeatures(const FeatureStack& stack);

}  // namespace deformservo::visp
