#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include <deformservo/control/pseudo_inverse.hpp>
#include <deformservo/core/check.hpp>

namespace deformservo {

void PseudoInverseConfig::validate() const {
  DS_REQUIRE(singular_threshold > 0 && singular_threshold < 1,
             "PseudoInverseConfig.singular_threshold",
             describe("must be in (0, 1) (relative to sigma_max), got ", singular_threshold));
  DS_REQUIRE(max_damping > 0 && std::isfinite(max_damping), "PseudoInverseConfig.max_damping",
             describe("must be positive (relative to sigma_max), got ", max_damping));
}

DampedPseudoInverse::DampedPseudoInverse(PseudoInverseConfig config) : config_(config) {
  config_.validate();
}

PseudoInverseReport DampedPseudoInverse::compute(
    const Eigen::Ref<const DeformationJacobian>& J,
    Eigen::Ref<Eigen::Matrix<double, kDof, Eigen::Dynamic>> Jplus) const {
  const auto h = J.rows();
  DS_REQUIRE(h > 0 && Jplus.cols() == h, "DampedPseudoInverse::compute",
             describe("J must be h x 3 with h > 0 and J+ 3 x h; got J ", h, " rows, J+ ",
                      Jplus.cols(), " columns"));
  PseudoInverseReport rep;
  rep.rank_expected = static_cast<int>(std::min<Eigen::Index>(h, kDof));
  const Mat3 JtJ = J.transpose().lazyProduct(J);
  Eigen::SelfAdjointEigenSolver<Mat3> es(JtJ);  // eigenvalues ascending
  const Vec3 eig = es.eigenvalues().cwiseMax(0.0);
  const int first = kDof - rep.rank_expected;  // below it: the structural null space when h < 3
  rep.sigma_min = std::sqrt(eig(first));
  rep.sigma_max = std::sqrt(eig(kDof - 1));
  const double eps = config_.singular_threshold * rep.sigma_max;
  double lambda2 = 0.0;
  if (!(rep.sigma_min >= eps)) {  // also J = 0
    rep.rank_deficient = true;
    const double r = eps > 0.0 ? rep.sigma_min / eps : 0.0;
    const double lmax = config_.max_damping * std::max(rep.sigma_max, 1e-300);
    lambda2 = (1.0 - r * r) * lmax * lmax;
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
