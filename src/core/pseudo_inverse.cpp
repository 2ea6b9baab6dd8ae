#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include <deformservo/control/pseudo_inverse.hpp>
#include <deformservo/core/check.hpp>

namespace deformservo {

void PseudoInverseConfig::validate() const {
  require(singular_threshold > 0 && std::isfinite(singular_threshold),
          "PseudoInverseConfig.singular_threshold",
          describe("must be positive, got ", singular_threshold));
  require(max_damping > 0 && std::isfinite(max_damping), "PseudoInverseConfig.max_damping",
          describe("must be positive, got ", max_damping));
}

DampedPseudoInverse::DampedPseudoInverse(PseudoInverseConfig config) : config_(config) {
  config_.validate();
}

PseudoInverseReport DampedPseudoInverse::compute(
    const Eigen::Ref<const DeformationJacobian>& J,
    Eigen::Ref<Eigen::Matrix<double, kDof, Eigen::Dynamic>> Jplus) const {
  const auto h = J.rows();
  require(h > 0 && Jplus.cols() == h, "DampedPseudoInverse::compute",
          describe("J must be h x 3 with h > 0 and J+ 3 x h; got J ", h, " rows, J+ ", Jplus.cols(),
                   " columns"));
  PseudoInverseReport rep;
  rep.rank_expected = static_cast<int>(std::min<Eigen::Index>(h, kDof));
  const Mat3 JtJ = J.transpose().lazyProduct(J);
  Eigen::SelfAdjointEigenSolver<Mat3> es(JtJ);  // eigenvalues ascending
  const Vec3 eig = es.eigenvalues().cwiseMax(0.0);
  const int first = kDof - rep.rank_expected;  // below it: the structural null space when h < 3
  rep.sigma_min = std::sqrt(eig(first));
  const double eps = config_.singular_threshold;
  double lambda2 = 0.0;
  if (rep.sigma_min < eps) {
    rep.rank_deficient = true;
    const double r = rep.sigma_min / eps;
    lambda2 = (1.0 - r * r) * config_.max_damping * config_.max_damping;
  }
  rep.damping = std::sqrt(lambda2);
  Vec3 f = Vec3::Zero();
  for (int i = first; i < kDof; ++i) {
    const double d = eig(i) + lambda2;
    f(i) = d > 0.0 ? 1.0 / d : 0.0;
  }
  const Mat3 W = es.eigenvectors() * f.asDiagonal() * es.eigenvectors().transpose();
  Jplus = W.lazyProduct(J.transpose());
  return rep;
}

}  // namespace deformservo
