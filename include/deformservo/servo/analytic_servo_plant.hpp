#pragma once
// The analytic plant (eqs 3, 6) as a ServoPlant: x integrates the commanded velocity exactly,
// s is the exact projection plus optional seeded Gaussian pixel noise.

#include <random>

#include <deformservo/model/analytic_plant.hpp>
#include <deformservo/servo/loops.hpp>

namespace deformservo {

class AnalyticServoPlant final : public ServoPlant {
 public:
  /// x0: initial end-effector position (m); pixel_noise: standard deviation (px); seed for it.
  AnalyticServoPlant(AnalyticPlant plant, Vec3 x0, double pixel_noise = 0.0,
                     std::uint64_t seed = 1);
  int markerCount() const override { return plant_.markerCount(); }
  void measure(Vec3& x, VecX& s, MarkerMask& valid) override;
  void command(const Vec3& v, double dt) override;

  const AnalyticPlant& plant() const { return plant_; }
  const Vec3& x() const { return x_; }
  void setX(const Vec3& x) { x_ = x; }

 private:
  AnalyticPlant plant_;
  Vec3 x_;
  double noise_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace deformservo
