// The run summary against hand-computed values, settle time that dips and rises again, the
// core loops' own ServoResult, no allocation per tick, and the comparison tables.

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <deformservo/estimation/registry.hpp>
#include <deformservo/experiment/run_summary.hpp>
#include <deformservo/features/feature.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/servo/analytic_servo_plant.hpp>
#include <deformservo/servo/paper_setups.hpp>

#include "experiment/synthetic_run.hpp"
#include "support/alloc_counter.hpp"

namespace deformservo {
namespace {

RunSummary synthetic() {
  RunSummaryAccumulator acc(testing::syntheticConfig());
  testing::syntheticRun([&](const TickRecord& r, const TickExtras& e) { acc.add(r, e); },
                        [&](double t, const VecX& dy) { acc.addFinalMeasurement(t, dy); });
  return acc.summary(1.25);
}

TEST(RunSummary, EveryFieldMatchesTheHandComputedValues) {
  const RunSummary s = synthetic();
  EXPECT_EQ(s.experiment, "synthetic \"point\"\\1");
  EXPECT_EQ(s.controller, "dynamic");
  EXPECT_EQ(s.estimator, "perspective");
  EXPECT_TRUE(s.converged);
  ASSERT_TRUE(s.settle_time_s.has_value());
  EXPECT_DOUBLE_EQ(*s.settle_time_s, 0.3) << "not 0.1: the error rose again at 0.2";
  ASSERT_EQ(s.initial_error.size(), 2);
  EXPECT_DOUBLE_EQ(s.initial_error[0], 3);
  EXPECT_DOUBLE_EQ(s.initial_error[1], 4);
  EXPECT_DOUBLE_EQ(s.initial_error_norm, 5);
  EXPECT_DOUBLE_EQ(s.final_error[0], 0);
  EXPECT_DOUBLE_EQ(s.final_error[1], 0.5);
  EXPECT_DOUBLE_EQ(s.final_error_norm, 0.5);
  EXPECT_NEAR(s.sim_time_s, 0.7, 1e-12);
  EXPECT_DOUBLE_EQ(s.wall_time_s, 1.25);
  EXPECT_EQ(s.ticks, 5);
  EXPECT_EQ(s.init_ticks, 2);
  EXPECT_DOUBLE_EQ(s.max_ee_speed, 4);
  ASSERT_TRUE(s.flow_rms.has_value());
  EXPECT_DOUBLE_EQ(*s.flow_rms, std::sqrt(3.5));
  EXPECT_DOUBLE_EQ(s.flow_rms_per_feature[0], std::sqrt(2.5));
  EXPECT_DOUBLE_EQ(s.flow_rms_per_feature[1], 1.0);
  ASSERT_TRUE(s.flow_roughness.has_value());
  EXPECT_NEAR(*s.flow_roughness, 25.0, 1e-12);
  ASSERT_TRUE(s.jacobian_rel_error.has_value());
  EXPECT_DOUBLE_EQ(*s.jacobian_rel_error, std::sqrt(2.0) / 4);
  EXPECT_EQ(s.deadline_misses, 2);
  EXPECT_EQ(s.saturated_ticks, 2);
  EXPECT_EQ(s.rank_deficient_ticks, 1);
  EXPECT_DOUBLE_EQ(s.threshold, 1.0);
  EXPECT_DOUBLE_EQ(s.dt, 0.1);
}

// J-hat and oracle pairs with known singular values, rotated out of the axes (a rotation keeps
// them): drift, the plant near singular, an estimate better than the plant, and ticks that are
// not samples.
TEST(RunSummary, RankLossAtTheOracleSamplesSplitsThePlantFromTheEstimatesDrift) {
  const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  auto J2 = [&](double s1, double s2) {
    DeformationJacobian J = DeformationJacobian::Zero(2, 3);
    J(0, 0) = s1;
    J(1, 1) = s2;
    return DeformationJacobian(J * R.transpose());
  };
  struct Case {
    ServoPhase phase;
    DeformationJacobian J, Jo;
    bool has_oracle;
  };
  const ServoPhase S = ServoPhase::kServo;
  const std::vector<Case> cases{
      {S, J2(1, 0.01), J2(2, 1), true},       // drift: the plant is well conditioned
      {S, J2(1, 0.001), J2(3, 0.003), true},  // both below 0.02: the plant near singular
      {S, J2(1, 0.5), J2(1, 0.01), true},     // the estimate is fine: no rank loss
      {S, J2(1, 0.001), J2(1, 1), false},     // no oracle: not a sample
      {ServoPhase::kInitialisation, J2(1, 0.001), J2(1, 0.0005), true},  // not the servo phase
  };
  RunSummaryConfig c = testing::syntheticConfig();
  RunSummaryAccumulator acc(c);
  const Vec3 x = Vec3::Zero(), v = Vec3::Zero();
  const VecX s = VecX::Zero(2), z = VecX::Zero(2);
  for (const Case& k : cases) {
    const TickRecord r{0.0, k.phase, x, v, s, z, z, z, z, k.J, false, false};
    TickExtras e;
    e.J_oracle = k.has_oracle ? &k.Jo : nullptr;
    acc.add(r, e);
  }
  const RunSummary sum = acc.summary(0.0);
  EXPECT_EQ(sum.oracle_samples, 3);
  EXPECT_EQ(sum.rank_loss_samples, 2);
  EXPECT_EQ(sum.rank_loss_plant_singular, 1);
  ASSERT_TRUE(sum.oracle_condition_min.has_value());
  EXPECT_NEAR(*sum.oracle_condition_min, 0.001, 1e-12);
  c.singular_threshold = 0.005;  // the law's bound decides: now only the singular case is below
  RunSummaryAccumulator strict(c);
  for (const Case& k : cases) {
    const TickRecord r{0.0, k.phase, x, v, s, z, z, z, z, k.J, false, false};
    TickExtras e;
    e.J_oracle = k.has_oracle ? &k.Jo : nullptr;
    strict.add(r, e);
  }
  EXPECT_EQ(strict.summary(0.0).rank_loss_samples, 1);
  EXPECT_EQ(strict.summary(0.0).rank_loss_plant_singular, 1);
  const RunSummary none = RunSummaryAccumulator(testing::syntheticConfig()).summary(0.0);
  EXPECT_EQ(none.oracle_samples, 0);
  EXPECT_FALSE(none.oracle_condition_min.has_value());
  c.singular_threshold = 0.0;
  EXPECT_THROW(RunSummaryAccumulator{c}, std::invalid_argument);
}

TEST(RunSummary, AnErrorThatRisesAgainAtTheEndHasNotConverged) {
  RunSummaryAccumulator acc(testing::syntheticConfig());
  testing::syntheticRun([&](const TickRecord& r, const TickExtras& e) { acc.add(r, e); },
                        [&](double t, const VecX&) {
                          VecX up(2);
                          up << 1.0, 0.0;  // exactly the threshold: not below
                          acc.addFinalMeasurement(t, up);
                        });
  acc.addDeadlineMisses(3);
  const RunSummary s = acc.summary(0);
  EXPECT_FALSE(s.converged);
  EXPECT_FALSE(s.settle_time_s.has_value());
  EXPECT_DOUBLE_EQ(s.final_error_norm, 1.0);
  EXPECT_EQ(s.deadline_misses, 5);
}

TEST(RunSummary, WithoutAFinalMeasurementTheLastTickDecides) {
  RunSummaryAccumulator acc(testing::syntheticConfig());
  testing::syntheticRun([&](const TickRecord& r, const TickExtras& e) { acc.add(r, e); },
                        [](double, const VecX&) {});
  const RunSummary s = acc.summary(0);
  EXPECT_TRUE(s.converged);
  EXPECT_DOUBLE_EQ(*s.settle_time_s, 0.3);
  EXPECT_DOUBLE_EQ(s.final_error_norm, 0.6);
}

TEST(RunSummary, NoOracleAndNoFlowGiveNone) {
  RunSummaryConfig c = testing::syntheticConfig();
  RunSummaryAccumulator acc(c);
  const Vec3 x = Vec3::Zero(), v = Vec3::Zero();
  const VecX s = VecX::Zero(2), y = VecX::Constant(2, 3.0), nan = VecX::Constant(2, std::nan(""));
  const DeformationJacobian J = DeformationJacobian::Zero(2, 3);
  acc.add({0.0, ServoPhase::kServo, x, v, s, y, y, nan, nan, J, false, false});
  const RunSummary r = acc.summary(0);
  EXPECT_FALSE(r.flow_rms.has_value());
  EXPECT_FALSE(r.jacobian_rel_error.has_value());
  EXPECT_TRUE(std::isnan(r.flow_rms_per_feature[0]));
  EXPECT_FALSE(r.converged);
}

TEST(RunSummary, RejectsBadConfigAndSizes) {
  RunSummaryConfig c = testing::syntheticConfig();
  c.h = 0;
  EXPECT_THROW(RunSummaryAccumulator{c}, std::invalid_argument);
  c = testing::syntheticConfig();
  c.threshold = -1;
  EXPECT_THROW(RunSummaryAccumulator{c}, std::invalid_argument);
  c = testing::syntheticConfig();
  c.dt = 0;
  EXPECT_THROW(RunSummaryAccumulator{c}, std::invalid_argument);
  RunSummaryAccumulator acc(testing::syntheticConfig());
  const Vec3 x = Vec3::Zero();
  const VecX three = VecX::Zero(3), two = VecX::Zero(2);
  const DeformationJacobian J = DeformationJacobian::Zero(2, 3);
  try {
    acc.add({0.0, ServoPhase::kServo, x, x, two, three, three, three, three, J, false, false});
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("h = 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(acc.addFinalMeasurement(0.0, three), std::invalid_argument);
  const DeformationJacobian J3 = DeformationJacobian::Zero(3, 3);
  TickExtras e;
  e.J_oracle = &J3;
  EXPECT_THROW(
      acc.add({0.0, ServoPhase::kServo, x, x, two, two, two, two, two, J, false, false}, e),
      std::invalid_argument);
}

TEST(RunSummary, AgreesWithTheServoLoopsOwnResult) {
  // Fig 20's dynamic law on the analytic point task: the loop's ServoResult is independent.
  const AnalyticScene scene = makePointScene();
  AnalyticServoPlant plant(scene.plant, scene.x0);
  auto estimator = makeEstimator("perspective", scene.plant.markerCount());
  const FlowServoConfig cfg = paperFlowConfig(scene.features, LawKind::kDynamic);
  FlowServoLoop loop(scene.features, scene.y_star, *estimator, cfg);
  RunSummaryConfig sc;
  sc.experiment = "point";
  sc.h = scene.features.dimension();
  sc.dt = cfg.dt;
  sc.threshold = cfg.small_val;
  RunSummaryAccumulator acc(sc);
  const ServoResult res = loop.run(plant, [&](const TickRecord& r) { acc.add(r); });
  acc.addFinalMeasurement(res);
  const RunSummary s = acc.summary(0);
  ASSERT_TRUE(res.converged);
  EXPECT_TRUE(s.converged);
  ASSERT_TRUE(s.settle_time_s.has_value());
  EXPECT_DOUBLE_EQ(*s.settle_time_s, res.settle_time);  // the loop stops at the first dip
  EXPECT_GT(*s.settle_time_s, 0.0);
  EXPECT_EQ(s.ticks, res.ticks);
  EXPECT_EQ(s.init_ticks, res.init_ticks);
  EXPECT_DOUBLE_EQ(s.max_ee_speed, res.max_speed);
  EXPECT_DOUBLE_EQ(s.final_error_norm, res.final_error_norm);
  EXPECT_TRUE(s.initial_error.isApprox(res.initial_error));
  EXPECT_NEAR(s.sim_time_s, static_cast<double>(res.ticks + res.init_ticks) * cfg.dt, 1e-9);
  ASSERT_TRUE(s.flow_rms.has_value());
  EXPECT_GT(*s.flow_rms, 0.0);
}

TEST(RunSummary, AddingATickAllocatesNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "allocation counting unavailable";
  RunSummaryConfig c = testing::syntheticConfig();
  RunSummaryAccumulator acc(c);
  const Vec3 x = Vec3::Zero(), v = Vec3(0.01, 0, 0);
  const VecX s = VecX::Zero(2), y = VecX::Constant(2, 3.0), f = VecX::Constant(2, 0.5);
  const DeformationJacobian J = DeformationJacobian::Ones(2, 3);
  const DeformationJacobian Jo = DeformationJacobian::Constant(2, 3, 2.0);
  TickExtras e;
  e.J_oracle = &Jo;
  acc.add({0.0, ServoPhase::kServo, x, v, s, y, y, f, y, J, false, false}, e);
  testing::AllocationCounter counter;
  for (int i = 1; i < 100; ++i) {
    acc.add({0.1 * i, ServoPhase::kServo, x, v, s, y, y, f, y, J, true, false}, e);
    acc.add({0.1 * i, ServoPhase::kInitialisation, x, v, s, y, y, f, y, J, false, false}, e);
  }
  acc.addFinalMeasurement(10.0, y);
  EXPECT_EQ(counter.count(), 0);
}

TEST(SummaryTable, MarkdownAndCsvHaveOneRowPerRunAndQuoteStrings) {
  RunSummary a = synthetic();
  RunSummary b = a;
  b.experiment = "compare, static";
  b.controller = "a|b";
  b.converged = false;
  b.settle_time_s.reset();
  b.jacobian_rel_error.reset();
  std::ostringstream md, csv;
  writeSummaryTableMarkdown({a, b}, md);
  writeSummaryTableCsv({a, b}, csv);
  const std::string m = md.str(), c = csv.str();
  EXPECT_EQ(std::count(m.begin(), m.end(), '\n'), 4);  // header, rule, 2 rows
  EXPECT_NE(m.find("| synthetic \"point\"\\1 | dynamic | perspective | yes | 0.3 | 5 | 0.5 | 4 |"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("a\\|b"), std::string::npos) << "a pipe must not split the cell";
  EXPECT_NE(m.find("| no | - |"), std::string::npos) << m;
  EXPECT_EQ(c.rfind("experiment,controller,estimator,converged,settle_time_s,", 0), 0u) << c;
  EXPECT_NE(c.find("\"synthetic \"\"point\"\"\\1\",dynamic,perspective,yes,0.3,5,0.5,4,"),
            std::string::npos)
      << c;
  EXPECT_NE(c.find("\"compare, static\",a|b,perspective,no,,5,"), std::string::npos) << c;
  EXPECT_EQ(summaryTableColumns().size(), 15u);
}

// summary.json parsed back by a strict JSON parser (check_summary.py reads it with Python's).
TEST(SummaryJson, RoundTripsNumbersAndWritesNullForNone) {
  RunSummary s;
  s.experiment = "a\"b\\c\n\x01";
  s.controller = "dynamic";
  s.estimator = "perspective";
  s.threshold = 1.0 / 3.0;
  s.dt = 0.004;
  s.converged = true;
  s.initial_error = VecX::Constant(2, 0.1);
  s.final_error = VecX(2);
  s.final_error << std::nan(""), -1e-300;
  s.initial_error_norm = std::numeric_limits<double>::infinity();
  s.ticks = 1234567890123L;
  s.flow_rms_per_feature = VecX(0);
  std::ostringstream os;
  writeSummaryJson(s, os);
  const std::string text = os.str();
  EXPECT_NE(text.find(R"("experiment": "a\"b\\c\n\u0001")"), std::string::npos) << text;
  const auto j = nlohmann::ordered_json::parse(text);
  std::vector<std::string> keys;
  for (const auto& item : j.items()) keys.push_back(item.key());
  ASSERT_EQ(keys.size(), 29u) << text;
  EXPECT_EQ(keys.front(), "experiment");
  EXPECT_EQ(keys.back(), "rank_deficient_ticks");
  EXPECT_EQ(j["experiment"], s.experiment);
  EXPECT_EQ(j["threshold"].get<double>(), 1.0 / 3.0) << "shortest round-trip text";
  EXPECT_EQ(j["dt"].get<double>(), 0.004);
  EXPECT_EQ(j["converged"], true);
  EXPECT_EQ(j["initial_error"][1].get<double>(), 0.1);
  EXPECT_TRUE(j["final_error"][0].is_null()) << "NaN is null";
  EXPECT_EQ(j["final_error"][1].get<double>(), -1e-300);
  EXPECT_TRUE(j["initial_error_norm"].is_null()) << "infinity is null";
  EXPECT_TRUE(j["settle_time_s"].is_null()) << "an empty optional is null";
  EXPECT_EQ(j["ticks"].get<long>(), 1234567890123L);
  EXPECT_TRUE(j["flow_rms_per_feature"].is_array() && j["flow_rms_per_feature"].empty());
  EXPECT_TRUE(j["features"].is_array() && j["features"].empty()) << "none known";
  EXPECT_TRUE(j["velocity_limits"].is_array() && j["velocity_limits"].empty());
}

TEST(SummaryJson, NamesEachFeatureWithItsUnitAndGivesTheLimits) {
  FeatureStack f(3);
  f.emplace<CurvatureFeature>(0, 1, 2, CurvatureSign::kUnsigned);
  f.emplace<LineAngleFeature>(1, 2, AngleReference::kVertical);
  f.emplace<PointFeature>(2);
  RunSummaryConfig c = testing::syntheticConfig();
  c.h = f.dimension();
  for (int r = 0; r < c.h; ++r) {
    c.feature_names.push_back(f.coordinateName(r));
    c.feature_units.emplace_back(f.unit(r));
  }
  c.velocity_limits = Vec3(0.05, 0.04, 0.03);
  const RunSummaryAccumulator acc(c);
  std::ostringstream os;
  writeSummaryJson(acc.summary(0.0), os);
  const auto j = nlohmann::ordered_json::parse(os.str());
  ASSERT_EQ(j["features"].size(), 4u) << os.str();
  const char* names[] = {"kappa(0,1,2)", "theta(1,2)", "u(2)", "v(2)"};
  const char* units[] = {"", "rad", "px", "px"};
  for (int r = 0; r < 4; ++r) {
    EXPECT_EQ(j["features"][r]["name"], names[r]);
    EXPECT_EQ(j["features"][r]["unit"], units[r]);
  }
  ASSERT_EQ(j["velocity_limits"].size(), 3u);
  EXPECT_EQ(j["velocity_limits"][2].get<double>(), 0.03);
  EXPECT_THROW(f.coordinateName(4), std::out_of_range);

  c.feature_units.pop_back();  // a name without its unit
  EXPECT_THROW(RunSummaryAccumulator{c}, std::invalid_argument);
}

}  // namespace
}  // namespace deformservo
