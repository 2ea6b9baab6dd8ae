#include "support/seeded.hpp"

#include <cstdlib>
#include <string>

namespace deformservo::testing {

std::uint64_t testSeed() {
  if (const char* env = std::getenv("DEFORMSERVO_TEST_SEED")) return std::stoull(env);
  return 20140612ULL;  // the paper's online publication date
}

int testCases(int quick) {
  if (const char* env = std::getenv("DEFORMSERVO_TEST_CASES")) return std::stoi(env);
  return quick;
}

}  // namespace deformservo::testing
