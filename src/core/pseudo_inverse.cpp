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

namespace {
// J^T J's eigen-decomposition (ascending) and the report's singular values, shared by the
// report alone and the pseudo-inverse.
PseudoInverseReport decompose(const Eigen::Ref<const DeformationJacobian>& J,
                              double singular_threshold, Eigen::SelfAdjointEigenSolver<Mat3>& es,
                              Vec3& eig) {
  PseudoInverseReport rep;
  rep.rank_expected = static_cast<int>(std::min<Eigen::Index>(J.rows(), kDof));
  const Mat3 JtJ = J.transpose().lazyProduct(J);
  es.compute(JtJ);
  eig = es.eigenvalues().cwiseMax(0.0);
  const int first = kDof - rep.rank_expected;  // below it: the structural null space when h < 3
  rep.sigma_min = std::sqrt(eig(first));
  rep.sigma_max = std::sqrt(eig(kDof - 1));
  rep.weak_direction = es.eigenvectors().col(first);
  // J = 0 is not deficient (0 >= 0): it has no scale, and its pseudo-inverse is 0.
  rep.rank_deficient = !(rep.sigma_min >= singular_threshold * rep.sigma_max);
  return rep;
}
}  // namespace

PseudoInverseReport singularReport(const Eigen::Ref<const DeformationJacobian>& J,
                                   double singular_threshold) {
  DS_REQUIRE(J.rows() > 0, "singularReport", "J must have at least one row");
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  Vec3 eig;
  return decompose(J, singular_threshold, es, eig);
}

PseudoInverseReport DampedPseudoInverse::compute(
    const Eigen::Ref<const DeformationJacobian>& J,
    Eigen::Ref<Eigen::Matrix<double, kDof, Eigen::Dynamic>> Jplus) const {
  const auto h = J.rows();
  DS_REQUIRE(h > 0 && Jplus.cols() == h, "DampedPseudoInverse::compute",
             describe("J must be h x 3 with h > 0 and J+ 3 x h; got J ", h, " rows, J+ ",
                      Jplus.cols(), " columns"));
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  Vec3 eig;
  PseudoInverseReport rep = decompose(J, config_.singular_threshold, es, eig);
  const int first = kDof - rep.rank_expected;
  const double eps = config_.singular_threshold * rep.sigma_max;
  double lambda2 = 0.0;
  if (rep.rank_deficient) {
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
