// The shared test helpers are themselves tested: a helper that cannot fail proves nothing.

#include <cmath>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "support/alloc_counter.hpp"
#include "support/numerical_gradient.hpp"
#include "support/seeded.hpp"

namespace deformservo::testing {
namespace {

TEST(CentralDifference, MatchesKnownDerivatives) {
  auto f = [](const Eigen::VectorXd& x) {
    Eigen::VectorXd y(2);
    y << std::sin(x(0)) * x(1), std::exp(x(1)) + x(0) * x(0);
    return y;
  };
  Eigen::VectorXd x(2);
  x << 0.7, -0.3;
  Eigen::MatrixXd expected(2, 2);
  expected << std::cos(0.7) * -0.3, std::sin(0.7), 2 * 0.7, std::exp(-0.3);
  EXPECT_LT(relativeError(centralDifference(f, x), expected), 1e-9);
}

TEST(CentralDifference, DetectsAWrongDerivative) {
  auto f = [](const Eigen::VectorXd& x) { return Eigen::VectorXd(x.array().square()); };
  Eigen::VectorXd x = Eigen::VectorXd::Constant(3, 2.0);
  const Eigen::MatrixXd wrong = Eigen::MatrixXd::Identity(3, 3);  // true derivative is 4 I
  EXPECT_GT(relativeError(centralDifference(f, x), wrong), 0.5);
}

TEST(AllocationCounter, CountsHeapAllocations) {
  if (!allocationCountingAvailable()) GTEST_SKIP() << "allocation counting off under ASan";
  AllocationCounter counter;
  auto p = std::make_unique<std::vector<double>>(100);
  EXPECT_GE(counter.count(), 2);
  AllocationCounter quiet;
  double sum = 0;
  for (double v : *p) sum += v;
  EXPECT_EQ(quiet.count(), 0);
  EXPECT_EQ(sum, 0.0);
}

TEST(Seeded, SameSeedSameSequence) {
  DS_SEEDED_RNG(a);
  std::mt19937_64 b(testSeed());
  EXPECT_EQ(a(), b());
}

}  // namespace
}  // namespace deformservo::testing
