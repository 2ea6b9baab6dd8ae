#pragma once
// The feature types by name: the one place that knows which deformation features exist, their
// names in experiment files, how many markers they read, the rows they add to y, their options,
// the paper's saturation bound of each row and how to build one. A new feature type is its own
// Feature class plus one entry in src/core/feature_registry.cpp.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <deformservo/features/feature.hpp>

namespace deformservo {

/// A choice a feature type takes, e.g. an angle's `reference`.
struct FeatureOption {
  std::string key;                  ///< its key under the feature in experiment files
  std::vector<std::string> values;  ///< the accepted values; the first is the default
};

struct FeatureEntry {
  std::string name;   ///< features[].type in experiment files; Feature::type() of what make gives
  int markers = 1;    ///< marker ids it reads: 1 is given as `marker`, more as `markers`
  int dimension = 1;  ///< rows h_j it adds to y
  std::vector<FeatureOption> options;
  /// alpha of eq 71 per row (the row's unit): the paper's saturation of the error.
  std::vector<double> saturation;
  /// The feature over `ids` (size `markers`, distinct) with `options` (one value per option,
  /// in the order of `options`, each among its values).
  std::function<std::unique_ptr<Feature>(const std::vector<int>& ids,
                                         const std::vector<std::string>& options)>
      make;
  /// make() with every option at its default.
  std::unique_ptr<Feature> makeDefault(const std::vector<int>& ids) const;
  /// Every combination of option values (one value per option, in the order of `options`):
  /// {{}} for a type without options.
  std::vector<std::vector<std::string>> optionChoices() const;
};

/// Every feature type, in the order the docs list them.
const std::vector<FeatureEntry>& featureRegistry();
/// The names, for messages: "point, angle or curvature".
std::string featureNames();
/// The entry of `name`; throws std::invalid_argument naming the accepted ones.
const FeatureEntry& findFeature(const std::string& name);

}  // namespace deformservo
