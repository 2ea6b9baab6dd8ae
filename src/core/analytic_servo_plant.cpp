#include <cmath>

#include <deformservo/core/check.hpp>
#include <deformservo/servo/analytic_servo_plant.hpp>

namespace deformservo {

AnalyticServoPlant::AnalyticServoPlant(AnalyticPlant plant, Vec3 x0, double pixel_noise,
                                       std::uint64_t seed)
    : plant_(std::move(plant)), x_(std::move(x0)), noise_(pixel_noise), rng_(seed) {
  DS_REQUIRE(x_.allFinite(), "AnalyticServoPlant", "x0 must be finite");
  DS_REQUIRE(pixel_noise >= 0 && std::isfinite(pixel_noise), "AnalyticServoPlant",
             describe("pixel noise must be >= 0, got ", pixel_noise));
}

void AnalyticServoPlant::measure(Vec3& x, VecX& s, MarkerMask& valid) {
  x = x_;
  plant_.pixels(x_, s);
  if (noise_ > 0) {
    for (Eigen::Index i = 0; i < s.size(); ++i) s(i) += noise_ * normal_(rng_);
  }
  valid.assign(static_cast<std::size_t>(markerCount()), 1);
}

void AnalyticServoPlant::command(const Vec3& v, double dt) {
  if (v.allFinite()) x_ += v * dt;  // a kinematically controlled arm tracks v exactly
}

}  // namespace deformservo
