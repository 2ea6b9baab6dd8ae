#include <cmath>

#include <deformservo/core/check.hpp>
#include <deformservo/estimation/estimator.hpp>

namespace deformservo {

PointJacobianEstimator::PointJacobianEstimator(int k) : k_(k) {
  DS_REQUIRE(k > 0, "PointJacobianEstimator", describe("marker count must be positive, got ", k));
  Js_ = PointJacobian::Zero(2 * k, kDof);
}

void PointJacobianEstimator::checkInput(const EstimatorInput& in, const char* who) const {
  DS_REQUIRE(in.dt > 0 && std::isfinite(in.dt), who, describe("dt must be positive, got ", in.dt));
  DS_REQUIRE(in.s.size() == 2 * k_ && in.sdot.size() == 2 * k_, who,
             describe("s and sdot must have 2k = ", 2 * k_, " entries, got ", in.s.size(), " and ",
                      in.sdot.size()));
  DS_REQUIRE(
      in.valid == nullptr || in.valid->empty() || in.valid->size() == static_cast<std::size_t>(k_),
      who, describe("valid mask must have k = ", k_, " entries"));
}

}  // namespace deformservo
