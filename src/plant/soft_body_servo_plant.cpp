#include <deformservo/core/check.hpp>
#include <deformservo/plant/soft_body_servo_plant.hpp>

namespace deformservo::plant {

SoftBodyServoPlant::SoftBodyServoPlant(SoftBodyPlant& plant, PerspectiveCamera camera,
                                       double pixel_noise, std::uint64_t seed)
    : plant_(plant),
      camera_(std::move(camera)),
      width_(plant.scene().camera.width),
      height_(plant.scene().camera.height),
      noise_(pixel_noise),
      rng_(seed) {
  DS_REQUIRE(pixel_noise >= 0.0, "SoftBodyServoPlant", "pixel noise must be >= 0");
}

SoftBodyServoPlant::SoftBodyServoPlant(SoftBodyPlant& plant)
    : SoftBodyServoPlant(plant, plant.scene().camera.camera(), plant.scene().camera.noise,
                         plant.scene().camera.seed) {}

void SoftBodyServoPlant::measure(Vec3& x, VecX& s, MarkerMask& valid) {
  const int k = markerCount();
  x = plant_.endEffector();
  if (s.size() != 2 * k) s.resize(2 * k);
  valid.assign(static_cast<std::size_t>(k), 1);
  for (int i = 0; i < k; ++i) {
    const Vec3 r = plant_.marker(i);
    const double z = camera_.depth(r);
    Vec2 p = camera_.project(r);
    if (noise_ > 0.0) p += noise_ * Vec2(normal_(rng_), normal_(rng_));
    const bool seen = plant_.healthy() && z > 0.0 && p.allFinite() && p.x() >= 0.0 &&
                      p.y() >= 0.0 && p.x() < width_ && p.y() < height_;
    s.segment<2>(2 * i) = p.allFinite() ? p : Vec2::Zero();
    valid[static_cast<std::size_t>(i)] = seen ? 1 : 0;
  }
}

void SoftBodyServoPlant::command(const Vec3& v, double dt) {
  Vec3 u = v;
  if (!u.allFinite()) {
    u.setZero();
    ++rejected_;
  }
  plant_.applyVelocity(u, dt);
}

}  // namespace deformservo::plant
