#include <algorithm>
#include <cmath>

#include <deformservo/core/check.hpp>
#include <deformservo/tracking/tracker.hpp>

namespace deformservo {

void IdealTrackerConfig::validate() const {
  DS_REQUIRE(std::isfinite(noise_std) && noise_std >= 0, "IdealTrackerConfig.noise_std",
             describe("must be >= 0 px, got ", noise_std));
  DS_REQUIRE(std::isfinite(dropout_rate) && dropout_rate >= 0 && dropout_rate < 1,
             "IdealTrackerConfig.dropout_rate", describe("must lie in [0, 1), got ", dropout_rate));
  DS_REQUIRE(delay_frames >= 0 && delay_frames <= 1000, "IdealTrackerConfig.delay_frames",
             describe("must lie in 0..1000, got ", delay_frames));
  DS_REQUIRE(width >= 0 && height >= 0, "IdealTrackerConfig.width/height", "must be >= 0");
  DS_REQUIRE(std::isfinite(occlusion.start) && std::isfinite(occlusion.duration) &&
                 occlusion.duration >= 0 && occlusion.marker >= -1,
             "IdealTrackerConfig.occlusion",
             "needs a marker index (-1 = none), a finite start and a duration >= 0 s");
}

IdealTracker::IdealTracker(int markers, IdealTrackerConfig config)
    : k_(markers), config_(config), rng_(config.seed), normal_(0.0, 1.0), uniform_(0.0, 1.0) {
  DS_REQUIRE(markers > 0, "IdealTracker", describe("needs at least one marker, got ", markers));
  config_.validate();
  DS_REQUIRE(
      config_.occlusion.marker < markers, "IdealTrackerConfig.occlusion.marker",
      describe("marker ", config_.occlusion.marker, " does not exist (", markers, " markers)"));
  ring_.resize(static_cast<std::size_t>(config_.delay_frames) + 1);
  for (MarkerMeasurement& m : ring_) {
    m.s = VecX::Constant(2 * k_, std::nan(""));
    m.valid.assign(static_cast<std::size_t>(k_), 0);
  }
}

void IdealTracker::reset() {
  rng_.seed(config_.seed);
  normal_.reset();
  frames_ = 0;
  for (MarkerMeasurement& m : ring_) {
    m.s.setConstant(std::nan(""));
    std::fill(m.valid.begin(), m.valid.end(), 0);
    m.ready = false;
    m.frame = -1;
  }
}

bool IdealTracker::track(const TrackerFrame& frame, MarkerMeasurement& out) {
  DS_REQUIRE(frame.truth != nullptr && static_cast<int>(frame.truth->size()) == k_,
             "IdealTracker::track", describe("needs the analytic pixels of all ", k_, " markers"));
  MarkerMeasurement& slot = ring_[static_cast<std::size_t>(frames_) % ring_.size()];
  slot.time = frame.time;
  slot.frame = frames_;
  slot.ready = true;
  for (int i = 0; i < k_; ++i) {
    const Vec2& p = (*frame.truth)[static_cast<std::size_t>(i)];
    bool ok = p.allFinite() && markerValid(frame.truth_visible, i);
    if (ok && config_.width > 0 && config_.height > 0)
      ok = p.x() >= -0.5 && p.y() >= -0.5 && p.x() < config_.width - 0.5 &&
           p.y() < config_.height - 0.5;
    // The random draws do not depend on visibility, so one marker's occlusion leaves the
    // noise sequence of the others unchanged.
    const double nu = normal_(rng_), nv = normal_(rng_);
    const bool dropped = config_.dropout_rate > 0 && uniform_(rng_) < config_.dropout_rate &&
                         frames_ > 0;  // frame 0 initialises the tracker on every marker
    if (frames_ > 0 && config_.occlusion.covers(i, frame.time)) ok = false;
    if (ok && !dropped) {
      slot.s(2 * i) = p.x() + config_.noise_std * nu;
      slot.s(2 * i + 1) = p.y() + config_.noise_std * nv;
      slot.valid[static_cast<std::size_t>(i)] = 1;
    } else {
      slot.s.segment<2>(2 * i).setConstant(std::nan(""));
      slot.valid[static_cast<std::size_t>(i)] = 0;
    }
  }
  ++frames_;
  // Until the delay has passed, the latest measurement there is: frame 0's.
  const long out_frame = std::max(0L, frames_ - 1 - config_.delay_frames);
  const MarkerMeasurement& src = ring_[static_cast<std::size_t>(out_frame) % ring_.size()];
  if (out.s.size() != 2 * k_) out.s.resize(2 * k_);
  out.s = src.s;
  out.valid = src.valid;
  out.time = src.time;
  out.frame = src.frame;
  out.ready = true;
  return true;
}

}  // namespace deformservo
