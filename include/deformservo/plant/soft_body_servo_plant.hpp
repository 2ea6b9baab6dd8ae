#pragma once
// core's ServoPlant over the Bullet plant: x is the end-effector position (the arm is idealised:
// it follows the commanded velocity exactly), s the markers projected analytically by the scene
// camera (eq 6, no distortion) plus optional seeded Gaussian pixel noise.

#include <random>

#include <deformservo/model/camera.hpp>
#include <deformservo/plant/soft_body_plant.hpp>
#include <deformservo/servo/loops.hpp>

namespace deformservo::plant {

class SoftBodyServoPlant final : public ServoPlant {
 public:
  /// plant must outlive this object. pixel_noise: standard deviation (px), seeded by seed.
  SoftBodyServoPlant(SoftBodyPlant& plant, PerspectiveCamera camera, double pixel_noise = 0.0,
                     std::uint64_t seed = 1);
  /// The scene's own camera rig and noise.
  explicit SoftBodyServoPlant(SoftBodyPlant& plant);

  int markerCount() const override { return plant_.markerCount(); }
  /// x (m, base frame), s (2k px); valid[i] = 0 for a marker behind the camera or outside the
  /// image, or for every marker once the plant is unhealthy.
  void measure(Vec3& x, VecX& s, MarkerMask& valid) override;
  /// Non-finite v is replaced by zero (counted in rejectedCommands()).
  void command(const Vec3& v, double dt) override;

  const SoftBodyPlant& plant() const { return plant_; }
  const PerspectiveCamera& camera() const { return camera_; }
  long rejectedCommands() const { return rejected_; }

 private:
  SoftBodyPlant& plant_;
  PerspectiveCamera camera_;
  int width_, height_;
  double noise_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  long rejected_ = 0;
};

}  // namespace deformservo::plant
