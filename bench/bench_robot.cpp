// Cost of the arm's per-tick work: Jacobian, the resolver of Algorithm 1 step 9, a full
// CartesianArm command (resolve + integrate + forward kinematics), and inverse kinematics.

#include <benchmark/benchmark.h>

#include <deformservo/robot/arm.hpp>

namespace deformservo {
namespace {

JointVector workPosture() {
  JointVector q;
  q << 0.2, 0.3, 1.6, 0.1, 1.2, -0.3;
  return q;
}

void BM_Jacobian(benchmark::State& state) {
  const ArmKinematics kin;
  JointVector q = workPosture();
  for (auto _ : state) {
    benchmark::DoNotOptimize(kin.jacobian(q));
    q(0) += 1e-9;
  }
}

void BM_ResolveTranslation(benchmark::State& state) {
  const ArmKinematics kin;
  const VelocityResolver res(kin);
  const JointVector q = workPosture();
  const Mat3 R = kin.toolPose(q).linear();
  JointVector omega;
  Vec3 v(0.01, -0.02, 0.005);
  for (auto _ : state) {
    res.resolveTranslation(q, v, R, omega);
    benchmark::DoNotOptimize(omega.data());
    v(0) += 1e-12;
  }
}

void BM_CartesianArmCommand(benchmark::State& state) {
  CartesianArm arm(ArmKinematics{}, workPosture());
  const Vec3 v(0.01, -0.02, 0.005);
  long n = 0;
  for (auto _ : state) {
    arm.command((n++ % 500 < 250) ? v : Vec3(-v), 0.004);  // back and forth
    benchmark::DoNotOptimize(arm.arm().x().data());
  }
}

void BM_InverseKinematics(benchmark::State& state) {
  const ArmKinematics kin;
  JointVector q_true = workPosture();
  q_true(1) += 0.2;
  const Pose target = kin.toolPose(q_true);
  for (auto _ : state) benchmark::DoNotOptimize(solveInverseKinematics(kin, target, workPosture()));
}

BENCHMARK(BM_Jacobian);
BENCHMARK(BM_ResolveTranslation);
BENCHMARK(BM_CartesianArmCommand);
BENCHMARK(BM_InverseKinematics)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace deformservo

BENCHMARK_MAIN();
