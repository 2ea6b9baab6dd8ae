#pragma once
// An "estimator" that returns the analytic plant's true point Jacobian: the exact-Jacobian
// assumption of Proposition 4.2, for tests of the control laws alone.

#include <deformservo/estimation/estimator.hpp>
#include <deformservo/model/analytic_plant.hpp>

namespace deformservo::testing {

class OracleEstimator final : public PointJacobianEstimator {
 public:
  explicit OracleEstimator(const AnalyticPlant& plant)
      : PointJacobianEstimator(plant.markerCount()), plant_(plant) {}
  std::string name() const override { return "oracle"; }
  void update(const EstimatorInput& in) override { Js_ = plant_.pointJacobian(in.x); }

 private:
  const AnalyticPlant& plant_;
};

}  // namespace deformservo::testing
