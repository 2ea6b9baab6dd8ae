#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include <deformservo/core/check.hpp>
#include <deformservo/estimation/flow_estimator.hpp>
#include <deformservo/model/parameters.hpp>

namespace deformservo {

namespace {
bool positiveDefinite(const Mat2& K) {
  return K.allFinite() && (K - K.transpose()).norm() <= 1e-12 * K.norm() && K(0, 0) > 0 &&
         K.determinant() > 0;
}
}  // namespace

void FlowEstimatorConfig::validate(int k) const {
  DS_REQUIRE((gamma.array() > 0).all() && gamma.allFinite(), "FlowEstimatorConfig.gamma",
             "every entry of Gamma_1's block (eq 68) must be positive and finite");
  DS_REQUIRE(K1.empty() || static_cast<int>(K1.size()) == k, "FlowEstimatorConfig.K1",
             describe("needs 0 or k = ", k, " blocks, got ", K1.size()));
  for (std::size_t i = 0; i < K1.size(); ++i) {
    DS_REQUIRE(positiveDefinite(K1[i]), "FlowEstimatorConfig.K1",
               describe("block ", i, " must be symmetric positive definite"));
  }
  DS_REQUIRE(std::isfinite(a_fixed) && a_fixed != 0.0, "FlowEstimatorConfig.a_fixed",
             describe("must be finite and non-zero, got ", a_fixed));
  DS_REQUIRE(min_depth > 0 && std::isfinite(min_depth), "FlowEstimatorConfig.min_depth",
             describe("must be positive, got ", min_depth));
  DS_REQUIRE(memory > 0 && std::isfinite(memory), "FlowEstimatorConfig.memory",
             describe("must be positive (s), got ", memory));
  DS_REQUIRE(filter_time > 0 && std::isfinite(filter_time), "FlowEstimatorConfig.filter_time",
             describe("must be positive (s), got ", filter_time));
}

FlowEstimator::FlowEstimator(int k, FlowEstimatorConfig config)
    : PointJacobianEstimator(k), config_(std::move(config)) {
  config_.validate(k);
  if (config_.K1.empty()) config_.K1.assign(static_cast<std::size_t>(k), Mat2::Identity());
  theta_ = VecX::Ones(kParamsPerPoint * k);  // section 6.3: theta-hat(0) = 1
  e_ = VecX::Zero(2 * k);
  z_ = VecX::Zero(k);
  if (config_.adaptation == FlowEstimatorConfig::Adaptation::kLeastSquares) {
    const Mat11 P0 = config_.gamma.asDiagonal();
    P_.assign(static_cast<std::size_t>(k), P0);
  }
  if (config_.regressor == FlowEstimatorConfig::Regressor::kFiltered)
    filters_.assign(static_cast<std::size_t>(k), RegressorFilter{});
}

void FlowEstimator::filterRegressor(int i, double dt, const Vec3& x, const Vec2& s) {
  RegressorFilter& f = filters_[static_cast<std::size_t>(i)];
  const Mat23 sx = s * x.transpose();
  if (!f.started) {  // every filtered derivative starts at 0
    f.started = true;
    f.x = x;
    f.s = s;
    f.sx = sx;
  }
  const double b = std::min(1.0, dt / config_.filter_time);
  f.x += b * (x - f.x);
  f.s += b * (s - f.s);
  f.sx += b * (sx - f.sx);
}

Mat11 FlowEstimator::gain(int i) const {
  DS_REQUIRE(i >= 0 && i < k_, "FlowEstimator::gain", describe("marker ", i, " of ", k_));
  if (P_.empty()) return config_.gamma.asDiagonal();
  return P_[static_cast<std::size_t>(i)];
}

namespace {

// F_i of eq 26 from x-dot and d/dt(s_i x^T), measured (eq 26) or filtered (kFiltered).
Mat2x11 regressionOf(const Vec3& xdot, const Mat23& sxdot) {
  Mat2x11 F = Mat2x11::Zero();
  F.block<1, 3>(0, 0) = xdot.transpose();
  F.block<1, 3>(1, 3) = xdot.transpose();
  F.block<2, 3>(0, 6) = -sxdot;  // -d/dt(mu x^T), -d/dt(nu x^T)
  return F;
}

}  // namespace

Mat2x11 FlowEstimator::regressionBlock(const Vec3& x, const Vec3& xdot, const Vec2& s,
                                       const Vec2& sdot) {
  Mat23 sxdot;
  sxdot.row(0) = (sdot.x() * x + s.x() * xdot).transpose();
  sxdot.row(1) = (sdot.y() * x + s.y() * xdot).transpose();
  return regressionOf(xdot, sxdot);
}

void FlowEstimator::refreshJacobian(int i, const Vec2& s, const Vec3& x) {
  const Vec11 th = theta_.segment<kParamsPerPoint>(kParamsPerPoint * i);
  double z = params::depth(th, x, config_.a_fixed);
  z_(i) = z;
  if (!(std::abs(z) >= config_.min_depth)) {  // eq 32 needs z-hat != 0
    z = std::copysign(config_.min_depth, z);
    ++guarded_;
  }
  Js_.block<2, kDof>(2 * i, 0) = params::depthIndependentJacobian(th, s) / z;
}

void FlowEstimator::update(const EstimatorInput& in) {
  checkInput(in, "FlowEstimator::update");
  guarded_ = 0;
  const double a = config_.a_fixed;
  for (int i = 0; i < k_; ++i) {
    const Vec2 s = in.s.segment<2>(2 * i);
    const Vec2 sdot = in.sdot.segment<2>(2 * i);
    const bool filtered = !filters_.empty();
    if (!markerValid(in.valid, i) || !s.allFinite() || !in.x.allFinite() ||
        (!filtered && (!sdot.allFinite() || !in.xdot.allFinite()))) {
      if (filtered) {  // bridge a short gap on the last pixel, restart after a long one
        RegressorFilter& f = filters_[static_cast<std::size_t>(i)];
        f.gap += in.dt;
        if (!f.started || f.gap > 0.2 * config_.filter_time || !in.x.allFinite()) {
          f.started = false;
        } else {
          filterRegressor(i, in.dt, in.x, f.last);
        }
      }
      continue;  // no measurement: hold theta_i and the last J-hat block
    }
    auto th = theta_.segment<kParamsPerPoint>(kParamsPerPoint * i);
    Mat2x11 F;
    Vec2 flow;  // a_i's factor: sdot_i, or its filtered derivative
    if (filtered) {
      RegressorFilter& f = filters_[static_cast<std::size_t>(i)];
      f.gap = 0.0;
      f.last = s;
      filterRegressor(i, in.dt, in.x, s);
      const double w = 1.0 / config_.filter_time;
      F = regressionOf(w * (in.x - f.x), w * (s * in.x.transpose() - f.sx));
      flow = w * (s - f.s);
    } else {
      F = regressionBlock(in.x, in.xdot, s, sdot);
      flow = sdot;
    }
    const Vec2 e = F * th - a * flow;  // eq 23 = F_i theta_i - a_i sdot_i exactly
    e_.segment<2>(2 * i) = e;
    const Mat2& K = config_.K1[static_cast<std::size_t>(i)];
    if (!P_.empty()) {
      // Recursive least squares on F theta = a sdot, weight K dt: with P = Gamma_1 the step is
      // the backward Euler one below; P then shrinks by what this measurement taught and
      // relaxes back toward its prior.
      Mat11& P = P_[static_cast<std::size_t>(i)];
      const Eigen::Matrix<double, kParamsPerPoint, 2> PFt = P * F.transpose();
      const Mat2 S = K.inverse() / in.dt + F * PFt;
      const Eigen::Matrix<double, kParamsPerPoint, 2> G = PFt * S.inverse();
      th -= G * e;
      P.noalias() -= G * PFt.transpose();
      const double r = std::min(1.0, in.dt / config_.memory);
      P = (1.0 - r) * (0.5 * (P + P.transpose())).eval();
      P.diagonal() += r * config_.gamma;
    } else if (config_.integration == Integration::kExplicit) {
      th -= in.dt * config_.gamma.cwiseProduct(F.transpose() * (K * e));  // eq 27
    } else {
      // Backward Euler of eq 27: theta+ = theta - Gamma F^T ((dt K)^-1 + F Gamma F^T)^-1 e.
      const Eigen::Matrix<double, kParamsPerPoint, 2> GFt =
          config_.gamma.asDiagonal() * F.transpose();
      const Mat2 S = K.inverse() / in.dt + F * GFt;
      th -= GFt * S.inverse() * e;
    }
    refreshJacobian(i, s, in.x);
  }
}

void FlowEstimator::setTheta(const Eigen::Ref<const VecX>& theta, const Vec3& x,
                             const Eigen::Ref<const VecX>& s) {
  DS_REQUIRE(theta.size() == theta_.size(), "FlowEstimator::setTheta",
             describe("theta must have 11k = ", theta_.size(), " entries, got ", theta.size()));
  DS_REQUIRE(s.size() == 2 * k_, "FlowEstimator::setTheta", "s must have 2k entries");
  theta_ = theta;
  guarded_ = 0;
  for (int i = 0; i < k_; ++i) refreshJacobian(i, s.segment<2>(2 * i), x);
}

double FlowEstimator::lyapunov(const Eigen::Ref<const VecX>& theta_true) const {
  DS_REQUIRE(theta_true.size() == theta_.size(), "FlowEstimator::lyapunov", "theta size mismatch");
  double L = 0.0;
  for (int i = 0; i < k_; ++i) {
    const Vec11 d = theta_.segment<kParamsPerPoint>(kParamsPerPoint * i) -
                    theta_true.segment<kParamsPerPoint>(kParamsPerPoint * i);
    L += 0.5 * d.cwiseAbs2().cwiseQuotient(config_.gamma).sum();  // eq 29
  }
  return L;
}

}  // namespace deformservo
