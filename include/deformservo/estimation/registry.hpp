#pragma once
// The estimators by name: the one place that knows which deformation-Jacobian estimators exist,
// their names in experiment files and flags, what their gains (estimator.gamma) mean and how
// to build one. A new estimator is its own class plus one entry in src/core/registry.cpp.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <deformservo/estimation/estimator.hpp>

namespace deformservo {

struct EstimatorEntry {
  std::string name;  ///< in experiment files (estimator.type) and flags (--estimator)
  /// The accepted sizes of estimator.gamma, and what its values are (for error messages).
  std::vector<std::size_t> gamma_sizes;
  std::string gamma_help;
  /// Checks the values of a gamma of an accepted size: empty, or why they are refused.
  std::function<std::string(const std::vector<double>& gamma)> check_gamma;
  /// An estimator for k markers; an empty gamma gives the paper's gains.
  std::function<std::unique_ptr<PointJacobianEstimator>(int k, const std::vector<double>& gamma)>
      make;
  /// Why `gamma` (non-empty) is refused: a size it does not take, or check_gamma's reason;
  /// empty when it is accepted.
  std::string gammaError(const std::vector<double>& gamma) const;
};

/// Every estimator, in the order the docs list them.
const std::vector<EstimatorEntry>& estimatorRegistry();
/// The names, for messages: "perspective, broyden or affine".
std::string estimatorNames();
/// The entry of `name`; throws std::invalid_argument naming the accepted ones.
const EstimatorEntry& findEstimator(const std::string& name);
/// findEstimator(name).make(k, gamma), gamma checked first (std::invalid_argument).
std::unique_ptr<PointJacobianEstimator> makeEstimator(const std::string& name, int k,
                                                      const std::vector<double>& gamma = {});

}  // namespace deformservo
