#pragma once
// Seeded randomness for property tests. The seed is printed and attached to every failure; set
// DEFORMSERVO_TEST_SEED to replay one, DEFORMSERVO_TEST_CASES to run more cases.

#include <cstdint>
#include <random>

#include <gtest/gtest.h>

namespace deformservo::testing {

/// The seed of this run: DEFORMSERVO_TEST_SEED if set, otherwise a fixed default, so CI is
/// reproducible.
std::uint64_t testSeed();
/// Number of random cases (DEFORMSERVO_TEST_CASES, default `quick`).
int testCases(int quick);

}  // namespace deformservo::testing

/// Declares a std::mt19937_64 `name` seeded from testSeed(), prints the seed, and traces it into
/// every assertion failure of the enclosing scope.
#define DS_SEEDED_RNG(name)                                                      \
  const std::uint64_t name##_seed = ::deformservo::testing::testSeed();          \
  std::mt19937_64 name(name##_seed);                                             \
  SCOPED_TRACE(::testing::Message() << "DEFORMSERVO_TEST_SEED=" << name##_seed); \
  ::testing::Test::RecordProperty("seed", std::to_string(name##_seed));          \
  std::printf("[   SEED   ] DEFORMSERVO_TEST_SEED=%llu\n",                       \
              static_cast<unsigned long long>(name##_seed))
