#include <cmath>
#include <stdexcept>

#include <deformservo/core/check.hpp>
#include <deformservo/estimation/affine_estimator.hpp>
#include <deformservo/estimation/broyden.hpp>
#include <deformservo/estimation/flow_estimator.hpp>
#include <deformservo/estimation/registry.hpp>

namespace deformservo {

namespace {

std::string positive(const std::vector<double>& g) {
  for (double x : g)
    if (!(x > 0 && std::isfinite(x))) return "must be > 0";
  return {};
}

std::vector<EstimatorEntry> makeRegistry() {
  std::vector<EstimatorEntry> r;
  r.push_back({"perspective",
               {11, 2},
               "the 11 diagonal gains of N_j (eq 68) or 2 (first six, last five)",
               positive,
               [](int k, const std::vector<double>& g) {
                 FlowEstimatorConfig c;
                 if (g.size() == 2) {
                   c.gamma.head<6>().setConstant(g[0]);
                   c.gamma.tail<5>().setConstant(g[1]);
                 } else if (g.size() == 11) {
                   for (int i = 0; i < 11; ++i) c.gamma(i) = g[static_cast<std::size_t>(i)];
                 }
                 return std::unique_ptr<PointJacobianEstimator>(
                     std::make_unique<FlowEstimator>(k, c));
               }});
  // The paper's model, identified by least squares from the filtered regression (no measured
  // velocity): on the analytic sheet after step 1's motion, J-hat is within 10 % of the plant's
  // with 0.3 px of pixel noise, where eq 27 on the eq 70 flow is 45 times off
  // (FlowEstimator.FilteredLeastSquaresIsRobustToPixelNoise).
  r.push_back({"perspective_ls",
               {3},
               "3 values: the prior covariance as a multiple of eq 68's N_j (100), the "
               "least-squares memory in s (10) and the regression's filter time in s (0.5)",
               positive,
               [](int k, const std::vector<double>& g) {
                 FlowEstimatorConfig c;
                 c.adaptation = FlowEstimatorConfig::Adaptation::kLeastSquares;
                 c.regressor = FlowEstimatorConfig::Regressor::kFiltered;
                 const std::vector<double> v =
                     g.empty() ? std::vector<double>{100.0, c.memory, c.filter_time} : g;
                 c.gamma *= v[0];
                 c.memory = v[1];
                 c.filter_time = v[2];
                 return std::unique_ptr<PointJacobianEstimator>(
                     std::make_unique<FlowEstimator>(k, c));
               }});
  r.push_back({"broyden",
               {1},
               "Gamma_B (section 6.6), one number in (0, 2)",
               [](const std::vector<double>& g) {
                 const std::string p = positive(g);
                 if (!p.empty()) return p;
                 return g[0] < 2.0 ? std::string() : std::string("Gamma_B must lie in (0, 2)");
               },
               [](int k, const std::vector<double>& g) {
                 BroydenConfig c;
                 if (!g.empty()) c.gain = g[0];
                 return std::unique_ptr<PointJacobianEstimator>(
                     std::make_unique<BroydenEstimator>(k, c));
               }});
  r.push_back({"affine",
               {1},
               "Gamma_A = gamma I (section 6.6), one number",
               positive,
               [](int k, const std::vector<double>& g) {
                 AffineEstimatorConfig c;
                 if (!g.empty()) c.gamma = g[0];
                 return std::unique_ptr<PointJacobianEstimator>(
                     std::make_unique<AffineEstimator>(k, c));
               }});
  return r;
}

}  // namespace

const std::vector<EstimatorEntry>& estimatorRegistry() {
  static const std::vector<EstimatorEntry> registry = makeRegistry();
  return registry;
}

std::string estimatorNames() { return joinNames(estimatorRegistry()); }

const EstimatorEntry& findEstimator(const std::string& name) {
  return findByName(estimatorRegistry(), name, "estimator");
}

std::string EstimatorEntry::gammaError(const std::vector<double>& gamma) const {
  bool size_ok = false;
  for (std::size_t n : gamma_sizes) size_ok = size_ok || n == gamma.size();
  if (!size_ok) return "expected " + gamma_help;
  // Beyond 1e6 an adaptation gain overflows the estimate within a few ticks.
  for (double g : gamma)
    if (!(std::abs(g) <= 1e6)) return "expected gains of at most 1e6, got " + std::to_string(g);
  return check_gamma(gamma);
}

std::unique_ptr<PointJacobianEstimator> makeEstimator(const std::string& name, int k,
                                                      const std::vector<double>& gamma) {
  const EstimatorEntry& e = findEstimator(name);
  if (!gamma.empty()) {
    const std::string why = e.gammaError(gamma);
    DS_REQUIRE(why.empty(), describe("estimator ", name, " gamma"), why);
  }
  return e.make(k, gamma);
}

}  // namespace deformservo
