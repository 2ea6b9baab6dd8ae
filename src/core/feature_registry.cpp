#include <utility>

#include <deformservo/core/check.hpp>
#include <deformservo/features/registry.hpp>

namespace deformservo {

namespace {

// alpha of eq 71 (section 6.3): 0.15 rad for an angle, 0.25 for a curvature, 20 px for a point.
std::vector<FeatureEntry> makeRegistry() {
  std::vector<FeatureEntry> r;
  r.push_back({"point",
               1,
               2,
               {},
               {20.0, 20.0},
               [](const std::vector<int>& ids, const std::vector<std::string>&) {
                 return std::unique_ptr<Feature>(std::make_unique<PointFeature>(ids[0]));
               }});
  r.push_back({"angle",
               2,
               1,
               {{"reference", {"vertical", "horizontal"}}},
               {0.15},
               [](const std::vector<int>& ids, const std::vector<std::string>& o) {
                 return std::unique_ptr<Feature>(std::make_unique<LineAngleFeature>(
                     ids[0], ids[1],
                     o[0] == "vertical" ? AngleReference::kVertical : AngleReference::kHorizontal));
               }});
  r.push_back({"curvature",
               3,
               1,
               {{"sign", {"signed", "unsigned"}}},
               {0.25},
               [](const std::vector<int>& ids, const std::vector<std::string>& o) {
                 return std::unique_ptr<Feature>(std::make_unique<CurvatureFeature>(
                     ids[0], ids[1], ids[2],
                     o[0] == "signed" ? CurvatureSign::kSigned : CurvatureSign::kUnsigned));
               }});
  return r;
}

}  // namespace

std::unique_ptr<Feature> FeatureEntry::makeDefault(const std::vector<int>& ids) const {
  std::vector<std::string> values;
  for (const FeatureOption& o : options) values.push_back(o.values.front());
  return make(ids, values);
}

std::vector<std::vector<std::string>> FeatureEntry::optionChoices() const {
  std::vector<std::vector<std::string>> choices = {{}};
  for (const FeatureOption& o : options) {
    std::vector<std::vector<std::string>> next;
    for (const auto& c : choices) {
      for (const std::string& v : o.values) {
        next.push_back(c);
        next.back().push_back(v);
      }
    }
    choices = std::move(next);
  }
  return choices;
}

const std::vector<FeatureEntry>& featureRegistry() {
  static const std::vector<FeatureEntry> registry = makeRegistry();
  return registry;
}

std::string featureNames() { return joinNames(featureRegistry()); }

const FeatureEntry& findFeature(const std::string& name) {
  return findByName(featureRegistry(), name, "feature type");
}

}  // namespace deformservo
