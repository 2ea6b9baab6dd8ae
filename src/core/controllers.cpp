#include <cmath>

#include <Eigen/Cholesky>

#include <deformservo/control/controllers.hpp>
#include <deformservo/core/check.hpp>

namespace deformservo {

void SaturatedPotential::validate(int h) const {
  DS_REQUIRE(Ky > 0 && std::isfinite(Ky), "SaturatedPotential.Ky",
             describe("K_y (eq 69) must be positive, got ", Ky));
  DS_REQUIRE(alpha.size() == h, "SaturatedPotential.alpha",
             describe("needs h = ", h, " bounds, got ", alpha.size()));
  DS_REQUIRE((alpha.array() > 0).all() && alpha.allFinite(), "SaturatedPotential.alpha",
             "every bound alpha_i must be positive and finite");
}

double SaturatedPotential::value(const Eigen::Ref<const VecX>& dy) const {
  double U = 0.0;
  for (Eigen::Index i = 0; i < dy.size(); ++i) {
    const double a = std::abs(dy(i));
    U += a <= alpha(i) ? 0.5 * a * a : alpha(i) * a - 0.5 * alpha(i) * alpha(i);
  }
  return Ky * U;
}

void SaturatedPotential::gradient(const Eigen::Ref<const VecX>& dy, Eigen::Ref<VecX> out) const {
  out = Ky * dy.cwiseMax(-alpha).cwiseMin(alpha);
}

void DynamicControllerConfig::validate(int h) const {
  potential.validate(h);
  DS_REQUIRE(D.rows() == h && D.cols() == h, "DynamicControllerConfig.D",
             describe("must be h x h = ", h, " x ", h, ", got ", D.rows(), " x ", D.cols()));
  DS_REQUIRE(D.allFinite() && (D - D.transpose()).norm() <= 1e-12 * D.norm(),
             "DynamicControllerConfig.D", "must be symmetric");
  Eigen::LLT<MatX> llt(D);
  DS_REQUIRE(llt.info() == Eigen::Success, "DynamicControllerConfig.D",
             "must be positive definite");
  pinv.validate();
}

DynamicStateController::DynamicStateController(int h, DynamicControllerConfig config)
    : h_(h), config_(std::move(config)), pinv_(config_.pinv) {
  DS_REQUIRE(h > 0, "DynamicStateController", describe("h must be positive, got ", h));
  config_.validate(h);
  p_ = VecX::Zero(h);
  grad_ = VecX::Zero(h);
  lhs_ = MatX::Identity(h, h);
  ldlt_.compute(lhs_);
  Jplus_.setZero(kDof, h);
}

void DynamicStateController::reset() { p_.setZero(); }

double DynamicStateController::hamiltonian(const Eigen::Ref<const VecX>& dy) const {
  return config_.potential.value(dy) + 0.5 * p_.squaredNorm();  // eq 38
}

ControlOutput DynamicStateController::step(const Eigen::Ref<const VecX>& dy,
                                           const Eigen::Ref<const DeformationJacobian>& J,
                                           double dt) {
  DS_REQUIRE(dy.size() == h_ && J.rows() == h_, "DynamicStateController::step",
             describe("dy must have h = ", h_, " entries and J h rows; got ", dy.size(), " and ",
                      J.rows()));
  DS_REQUIRE(dt > 0 && std::isfinite(dt), "DynamicStateController::step",
             describe("dt must be positive, got ", dt));
  ControlOutput out;
  if (!dy.allFinite()) return out;  // hold p; zero command
  if (dt != ldlt_dt_) {             // (I + dt D), refactored only when the period changes
    lhs_ = MatX::Identity(h_, h_) + dt * config_.D;
    ldlt_.compute(lhs_);
    ldlt_dt_ = dt;
  }
  config_.potential.gradient(dy, grad_);
  grad_ = p_ - dt * grad_;  // eq 36, backward Euler on -D p
  p_ = ldlt_.solve(grad_);
  if (!J.allFinite()) return out;
  out.pinv = pinv_.compute(J, Jplus_);
  out.v = Jplus_.lazyProduct(p_);  // eq 34
  return out;
}

void StaticControllerConfig::validate() const {
  DS_REQUIRE(lambda > 0 && std::isfinite(lambda), "StaticControllerConfig.lambda",
             describe("lambda (eq 73) must be positive, got ", lambda));
  pinv.validate();
}

StaticStateController::StaticStateController(int h, StaticControllerConfig config)
    : h_(h), config_(config), pinv_(config.pinv) {
  DS_REQUIRE(h > 0, "StaticStateController", describe("h must be positive, got ", h));
  config_.validate();
  Jplus_.setZero(kDof, h);
}

ControlOutput StaticStateController::step(const Eigen::Ref<const VecX>& dy,
                                          const Eigen::Ref<const DeformationJacobian>& J) {
  DS_REQUIRE(dy.size() == h_ && J.rows() == h_, "StaticStateController::step",
             describe("dy must have h = ", h_, " entries and J h rows; got ", dy.size(), " and ",
                      J.rows()));
  ControlOutput out;
  if (!dy.allFinite() || !J.allFinite()) return out;
  out.pinv = pinv_.compute(J, Jplus_);
  out.v = -config_.lambda * Jplus_.lazyProduct(dy);  // eq 73
  return out;
}

VelocityLimiter::VelocityLimiter(const Eigen::Ref<const VecX>& limits, SaturationMode mode)
    : c_(limits), mode_(mode) {
  DS_REQUIRE(c_.size() > 0 && (c_.array() > 0).all() && c_.allFinite(), "VelocityLimiter",
             "every limit c_i (eq 2) must be positive and finite");
}

VelocityLimiter::Result VelocityLimiter::apply(Eigen::Ref<VecX> v) const {
  DS_REQUIRE(v.size() == c_.size(), "VelocityLimiter::apply",
             describe("v has ", v.size(), " components, limits have ", c_.size()));
  Result r;
  if (!v.allFinite()) {
    v.setZero();
    r.non_finite = true;
    return r;
  }
  if (mode_ == SaturationMode::kScale) {
    const double ratio = (v.cwiseAbs().array() / c_.array()).maxCoeff();
    if (ratio > 1.0) {
      v /= ratio;
      v = v.cwiseMax(-c_).cwiseMin(c_);  // guard the last ulp
      r.saturated = true;
    }
  } else {
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      if (std::abs(v(i)) > c_(i)) {
        v(i) = std::copysign(c_(i), v(i));
        r.saturated = true;
      }
    }
  }
  return r;
}

VelocityLimiter::Result VelocityLimiter::apply(Vec3& v) const {
  Eigen::Ref<VecX> ref(v);
  return apply(ref);
}

}  // namespace deformservo
