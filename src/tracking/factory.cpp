#include <deformservo/core/check.hpp>
#include <deformservo/tracking/factory.hpp>

namespace deformservo {

TrackerKind trackerKindFromString(const std::string& value, const std::string& key) {
  if (value == "ideal") return TrackerKind::kIdeal;
  if (value == "klt") return TrackerKind::kKlt;
  throw std::invalid_argument(key + ": unknown tracker \"" + value + "\", expected ideal or klt");
}

const char* toString(TrackerKind kind) { return kind == TrackerKind::kIdeal ? "ideal" : "klt"; }

std::unique_ptr<MarkerTracker> makeTracker(const TrackerSettings& s) {
  if (s.kind == TrackerKind::kIdeal) return std::make_unique<IdealTracker>(s.markers, s.ideal);
  DS_REQUIRE(s.markers == 0 || s.markers == static_cast<int>(s.klt.initial_pixels.size()),
             "TrackerSettings.klt.initial_pixels",
             describe("has ", s.klt.initial_pixels.size(), " pixels for ", s.markers, " markers"));
  return std::make_unique<KltTracker>(s.klt);
}

}  // namespace deformservo
