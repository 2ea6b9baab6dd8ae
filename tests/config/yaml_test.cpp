// The strict reader: every error kind names the file, the line and the dotted key path.

#include <gtest/gtest.h>

#include <deformservo/config/yaml.hpp>

namespace deformservo::config {
namespace {

std::shared_ptr<const Source> src(const std::string& file = "test.yaml") {
  return std::make_shared<const Source>(Source{file, {}});
}

// Runs f, expects a ConfigError and returns it.
template <typename F>
ConfigError expectError(F f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError thrown";
  return ConfigError("", 0, "", "");
}

const char* kDoc =
    "a: 1.5\n"          // line 1
    "b:\n"              // line 2
    "  c: 3\n"          // line 3
    "  d: [1, 2, 3]\n"  // line 4
    "  e: text\n"       // line 5
    "f: true\n";        // line 6

TEST(MapReader, ReadsTypedValuesAndDefaults) {
  const MapReader r(YAML::Load(kDoc), src(), "");
  EXPECT_DOUBLE_EQ(r.required<double>("a"), 1.5);
  EXPECT_TRUE(r.required<bool>("f"));
  const MapReader b = r.map("b");
  EXPECT_EQ(b.required<int>("c"), 3);
  EXPECT_EQ(b.required<Vec3>("d"), Vec3(1, 2, 3));
  EXPECT_EQ(b.required<std::string>("e"), "text");
  EXPECT_EQ(b.optional<int>("missing", 7), 7);
  EXPECT_NO_THROW(b.finish());
  EXPECT_NO_THROW(r.finish());
}

TEST(MapReader, UnknownKeyNamesFileLineAndPath) {
  const MapReader r(YAML::Load(kDoc), src(), "");
  const MapReader b = r.map("b");
  b.required<int>("c");
  b.required<Vec3>("d");
  const ConfigError e = expectError([&] { b.finish(); });
  EXPECT_EQ(e.file(), "test.yaml");
  EXPECT_EQ(e.line(), 5);
  EXPECT_EQ(e.key(), "b.e");
  EXPECT_NE(std::string(e.what()).find("test.yaml:5: b.e: unknown key"), std::string::npos)
      << e.what();
  EXPECT_NE(std::string(e.what()).find("c, d"), std::string::npos) << e.what();
}

// yaml-cpp marks a block map at its first entry: the error must point at the unknown key's own
// line, not at the line below it where its value starts.
TEST(MapReader, UnknownKeyWithAMapOrSequenceValueNamesTheKeysLine) {
  const char* doc =
      "a: 1\n"         // line 1
      "extra:\n"       // line 2
      "  nested: 2\n"  // line 3
      "  more: 3\n"    // line 4
      "listed:\n"      // line 5
      "  - 1\n";       // line 6
  const MapReader r(YAML::Load(doc), src(), "");
  r.required<int>("a");
  const ConfigError e = expectError([&] { r.finish(); });
  EXPECT_EQ(e.key(), "extra");
  EXPECT_EQ(e.line(), 2) << e.what();
  const MapReader r2(YAML::Load(doc), src(), "");
  r2.required<int>("a");
  r2.has("extra");
  const ConfigError e2 = expectError([&] { r2.finish(); });
  EXPECT_EQ(e2.key(), "listed");
  EXPECT_EQ(e2.line(), 5) << e2.what();
}

// A key that is a sequence or a map can never be read: finish() must refuse it even when every
// plain key was read.
TEST(MapReader, NonScalarKeysAreErrors) {
  for (const char* doc : {"a: 1\n? [x, y]\n: 2\n", "a: 1\n? {x: 1}\n: 2\n"}) {
    const MapReader r(YAML::Load(doc), src(), "");
    r.required<int>("a");
    const ConfigError e = expectError([&] { r.finish(); });
    EXPECT_EQ(e.file(), "test.yaml");
    EXPECT_NE(std::string(e.what()).find("keys must be plain names"), std::string::npos)
        << e.what();
  }
}

TEST(MapReader, MissingKeyNamesTheParentMapLine) {
  const MapReader r(YAML::Load(kDoc), src(), "");
  const MapReader b = r.map("b");
  const ConfigError e = expectError([&] { b.required<double>("g"); });
  EXPECT_EQ(e.line(), 3);  // the map b starts at its first entry
  EXPECT_EQ(e.key(), "b.g");
  EXPECT_NE(std::string(e.what()).find("missing required key"), std::string::npos);
}

TEST(MapReader, WrongTypesSayWhatWasExpected) {
  const MapReader r(YAML::Load(kDoc), src(), "");
  const MapReader b = r.map("b");
  ConfigError e = expectError([&] { b.required<double>("e"); });
  EXPECT_EQ(e.line(), 5);
  EXPECT_NE(e.what_expected().find("expected a number, got 'text'"), std::string::npos);
  e = expectError([&] { b.required<Vec3>("c"); });
  EXPECT_EQ(e.key(), "b.c");
  EXPECT_NE(e.what_expected().find("3 numbers"), std::string::npos);
  e = expectError([&] { b.required<int>("d"); });
  EXPECT_NE(e.what_expected().find("expected an integer, got a sequence"), std::string::npos);
  e = expectError([&] { r.required<bool>("a"); });
  EXPECT_EQ(e.line(), 1);
  EXPECT_NE(e.what_expected().find("true or false"), std::string::npos);
  e = expectError([&] { r.map("a"); });
  EXPECT_EQ(e.key(), "a");
  EXPECT_NE(e.what_expected().find("expected a map"), std::string::npos);
}

TEST(MapReader, RangesAndChoices) {
  const MapReader r(YAML::Load("x: -3\nn: 12\nm: cube\n"), src(), "root");
  ConfigError e = expectError([&] { r.number("x", 0.0, 1.0, true); });
  EXPECT_EQ(e.key(), "root.x");
  EXPECT_EQ(e.line(), 1);
  EXPECT_NE(e.what_expected().find("in (0, 1], got -3"), std::string::npos) << e.what();
  e = expectError([&] { r.integer("n", 1, 10); });
  EXPECT_EQ(e.line(), 2);
  EXPECT_NE(e.what_expected().find("[1, 10], got 12"), std::string::npos);
  e = expectError([&] { r.choice("m", {"box", "sphere"}); });
  EXPECT_EQ(e.line(), 3);
  EXPECT_NE(e.what_expected().find("one of box, sphere, got 'cube'"), std::string::npos);
  EXPECT_DOUBLE_EQ(r.number("x", -5.0, 0.0), -3.0);
}

TEST(MapReader, NonFiniteNumbersAreRejected) {
  const MapReader r(YAML::Load("x: .nan\ny: .inf\n"), src(), "");
  EXPECT_THROW(r.required<double>("x"), ConfigError);
  EXPECT_THROW(r.required<double>("y"), ConfigError);
}

TEST(MapReader, SequencesOfMapsCarryIndexedPaths) {
  const MapReader r(YAML::Load("items:\n  - a: 1\n  - b: 2\n"), src(), "");
  const std::vector<MapReader> items = readMapSequence(r, "items");
  ASSERT_EQ(items.size(), 2u);
  const ConfigError e = expectError([&] { items[1].required<int>("a"); });
  EXPECT_EQ(e.key(), "items[1].a");
  EXPECT_EQ(e.line(), 3);
}

// yaml-cpp keeps both entries of a repeated key and n[key] returns the first: the reader must
// refuse the file rather than ignore the second value.
TEST(MapReader, DuplicateKeysAreErrorsAtTheSecondOne) {
  const char* doc =
      "period: 0.004\n"  // line 1
      "b:\n"             // line 2
      "  c: 1\n"         // line 3
      "period: -1\n";    // line 4
  const ConfigError e = expectError([&] { MapReader(YAML::Load(doc), src(), ""); });
  EXPECT_EQ(e.line(), 4);
  EXPECT_EQ(e.key(), "period");
  EXPECT_NE(std::string(e.what()).find("duplicate key (first on line 1)"), std::string::npos)
      << e.what();
  const MapReader r(YAML::Load("b:\n  c: 1\n  c: 2\n"), src(), "");
  const ConfigError nested = expectError([&] { r.map("b"); });
  EXPECT_EQ(nested.key(), "b.c");
  EXPECT_EQ(nested.line(), 3);
}

TEST(LoadFile, ASecondDocumentIsAnError) {
  const std::string path = ::testing::TempDir() + "/two_documents.yaml";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("a: 1\n---\nperiod: -1\n", f);
    std::fclose(f);
  }
  const ConfigError e = expectError([&] { loadFile(path); });
  EXPECT_EQ(e.file(), path);
  EXPECT_EQ(e.line(), 3);
  EXPECT_NE(std::string(e.what()).find("one YAML document, got 2"), std::string::npos) << e.what();
}

TEST(LoadFile, MissingFileAndSyntaxErrors) {
  ConfigError e = expectError([] { loadFile("/nonexistent/file.yaml"); });
  EXPECT_EQ(e.file(), "/nonexistent/file.yaml");
  EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  const std::string path = ::testing::TempDir() + "/bad_syntax.yaml";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("a: 1\nb: [1, 2\nc: 3\n", f);
    std::fclose(f);
  }
  e = expectError([&] { loadFile(path); });
  EXPECT_EQ(e.file(), path);
  EXPECT_GT(e.line(), 1);
  EXPECT_NE(std::string(e.what()).find("syntax"), std::string::npos);
}

TEST(ApplyOverride, SetsNestedValuesAndSequenceEntries) {
  YAML::Node root = YAML::Load("a:\n  b: 1\nlist:\n  - x: 1\n  - x: 2\n");
  applyOverride(root, "a.b=2.5");
  applyOverride(root, "a.c=[1, 2, 3]");
  applyOverride(root, "list.1.x=9");
  applyOverride(root, "new.key=hello");
  EXPECT_DOUBLE_EQ(root["a"]["b"].as<double>(), 2.5);
  EXPECT_EQ(root["a"]["c"].size(), 3u);
  EXPECT_EQ(root["list"][1]["x"].as<int>(), 9);
  EXPECT_EQ(root["new"]["key"].as<std::string>(), "hello");
}

TEST(ApplyOverride, MalformedAssignmentsAreErrors) {
  YAML::Node root = YAML::Load("a: 1\nlist: [1, 2]\n");
  EXPECT_THROW(applyOverride(root, "novalue"), ConfigError);
  EXPECT_THROW(applyOverride(root, "=3"), ConfigError);
  EXPECT_THROW(applyOverride(root, "a..b=3"), ConfigError);
  EXPECT_THROW(applyOverride(root, "a.b=3"), ConfigError);  // a is a scalar
  EXPECT_THROW(applyOverride(root, "list.5=3"), ConfigError);
  EXPECT_THROW(applyOverride(root, "a=[1, 2"), ConfigError);
  const ConfigError e = expectError([&] { applyOverride(root, "list.x=3"); });
  EXPECT_EQ(e.file(), "<override>");
  EXPECT_EQ(e.key(), "list.x");
}

TEST(ApplyOverride, ErrorsInOverriddenValuesNameTheOverride) {
  YAML::Node root = YAML::Load("a: 1\nb: 2\n");
  applyOverride(root, "a=oops");
  applyOverride(root, "zzz=1");
  const auto s = std::make_shared<const Source>(Source{"f.yaml", {"a=oops", "zzz=1"}});
  const MapReader r(root, s, "");
  ConfigError e = expectError([&] { r.required<double>("a"); });
  EXPECT_EQ(e.line(), 0);
  EXPECT_EQ(e.key(), "a");
  EXPECT_NE(std::string(e.what()).find("override"), std::string::npos) << e.what();
  r.required<int>("b");
  e = expectError([&] { r.finish(); });
  EXPECT_EQ(e.key(), "zzz");
  EXPECT_NE(std::string(e.what()).find("override"), std::string::npos) << e.what();
}

}  // namespace
}  // namespace deformservo::config
