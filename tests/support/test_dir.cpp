#include "support/test_dir.hpp"

#include <filesystem>

#include <gtest/gtest.h>

namespace deformservo::testing {

std::string testOutDir(const std::string& group, const std::string& suffix) {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string test = info != nullptr ? std::string(info->name()) : std::string("none");
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / group / (test + suffix);
  std::filesystem::remove_all(dir);
  return dir.string();
}

}  // namespace deformservo::testing
