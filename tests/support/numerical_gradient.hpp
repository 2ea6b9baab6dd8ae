#pragma once
// Central-difference Jacobian shared by every test of an analytic derivative (itself tested in
// support_test.cpp against functions with known derivatives).

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

namespace deformservo::testing {

/// d f / d x at x by central differences, with a step relative to |x_j| (floor `step`).
/// f maps an n-vector to an m-vector; the result is m x n.
template <typename F>
Eigen::MatrixXd centralDifference(const F& f, const Eigen::VectorXd& x, double step = 1e-6) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    const double h = step * std::max(1.0, std::abs(x(j)));
    Eigen::VectorXd xp = x, xm = x;
    xp(j) += h;
    xm(j) -= h;
    J.col(j) = (f(xp) - f(xm)) / (2.0 * h);
  }
  return J;
}

/// Largest entry-wise difference relative to max(1, |reference|_max).
inline double relativeError(const Eigen::MatrixXd& a, const Eigen::MatrixXd& reference) {
  return (a - reference).cwiseAbs().maxCoeff() / std::max(1.0, reference.cwiseAbs().maxCoeff());
}

}  // namespace deformservo::testing
