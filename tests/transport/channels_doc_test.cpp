// docs/channels.md lists exactly the channels of channels.hpp, with the same types and
// publishers, and every listed type has a file in lcmtypes/.

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <tuple>

#include <gtest/gtest.h>

#include <deformservo/transport/channels.hpp>

namespace deformservo::testing {
namespace {

using Row = std::tuple<std::string, std::string, std::string>;

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" `");
  const auto e = s.find_last_not_of(" `");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

TEST(ChannelsDoc, TableMatchesTheHeader) {
  std::ifstream in(DEFORMSERVO_CHANNELS_DOC);
  ASSERT_TRUE(in) << "cannot read " << DEFORMSERVO_CHANNELS_DOC;
  std::set<Row> documented;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("| `", 0) != 0) continue;  // table rows with a channel name
    std::stringstream ss(line.substr(1));
    std::string name, type, publisher;
    std::getline(ss, name, '|');
    std::getline(ss, type, '|');
    std::getline(ss, publisher, '|');
    documented.emplace(trim(name), trim(type), trim(publisher));
  }
  std::set<Row> declared;
  for (const auto& c : channels::kAll) {
    declared.emplace(std::string(c.name), std::string(c.type), std::string(c.publisher));
  }
  EXPECT_EQ(documented, declared);
}

TEST(ChannelsDoc, EveryTypeHasItsLcmFile) {
  const std::filesystem::path doc(DEFORMSERVO_CHANNELS_DOC);
  const auto lcmtypes = doc.parent_path().parent_path() / "lcmtypes";
  for (const auto& c : channels::kAll) {
    const std::string type(c.type.substr(c.type.find('.') + 1));
    EXPECT_TRUE(std::filesystem::exists(lcmtypes / (type + ".lcm"))) << type;
  }
}

}  // namespace
}  // namespace deformservo::testing
