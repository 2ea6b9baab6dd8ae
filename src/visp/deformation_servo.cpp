#include <cmath>

#include <visp3/core/vpVelocityTwistMatrix.h>

#include <deformservo/core/check.hpp>
#include <deformservo/visp/deformation_servo.hpp>

namespace deformservo::visp {

vpMatrix DeformationServo::endEffectorJacobian(ServoDof dof) {
  const unsigned int n = dof == ServoDof::kTwist ? 6 : 3;
  vpMatrix eJe(6, n, 0.0);
  for (unsigned int i = 0; i < n; ++i) eJe[i][i] = 1.0;
  return eJe;
}

void DeformationServo::configure(vpServo& task, double lambda, ServoDof dof) {
  DS_REQUIRE(lambda > 0 && std::isfinite(lambda), "DeformationServo",
             describe("lambda must be positive and finite, got ", lambda));
  task.setServo(vpServo::EYEINHAND_L_cVe_eJe);
  task.setInteractionMatrixType(vpServo::CURRENT, vpServo::PSEUDO_INVERSE);
  task.set_cVe(vpVelocityTwistMatrix());  // identity
  task.set_eJe(endEffectorJacobian(dof));
  task.setLambda(lambda);
}

DeformationServo::DeformationServo(double lambda, ServoDof dof)
    : dof_(dof), eJe_(endEffectorJacobian(dof)) {
  configure(task_, lambda, dof);
}

void DeformationServo::addFeature(vpBasicFeature& s, vpBasicFeature& s_star, unsigned int select) {
  task_.addFeature(s, s_star, select);
}

void DeformationServo::addFeature(vpBasicFeature& s, unsigned int select) {
  task_.addFeature(s, select);
}

vpColVector DeformationServo::computeControlLaw() {
  task_.set_eJe(eJe_);
  return task_.computeControlLaw();
}

}  // namespace deformservo::visp
