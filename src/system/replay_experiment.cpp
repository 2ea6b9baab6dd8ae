// Estimators replayed over a run's channels, with the experiment's features and filters, and
// judged as summary.json judges the run's own (RunSummaryAccumulator: one implementation).

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <deformservo/core/check.hpp>
#include <deformservo/estimation/registry.hpp>
#include <deformservo/experiment/run_summary.hpp>
#include <deformservo/system/experiment.hpp>

namespace deformservo {

using runner::ExperimentSpec;

namespace {

EstimatorReplay replayOne(const RunChannels& ch, const ExperimentSpec& spec,
                          const std::string& name,
                          const std::function<void(const JacobianEstimate&)>& out) {
  ExperimentSpec s = spec;
  s.estimator.type = name;
  if (name != spec.estimator.type) s.estimator.gamma.clear();  // another's gains: the paper's
  const std::unique_ptr<Estimate> estimate = makeEstimate(s);
  const FeatureStack features = spec.featureStack();
  const int h = features.dimension();
  const FlowServoConfig fc = runner::flowConfig(spec, features);
  // x-dot filtered as the command process filters it for m = J-hat x-dot (eq 71).
  FlowRates rates(features.markerCount(), fc.flow_gamma, fc.sdot_observer);
  RunSummaryAccumulator acc(runner::summaryConfig(s, features));

  EstimatorReplay r;
  r.estimator = name;
  JacobianEstimate J;
  VecX y(h), m(h), y_oracle(h);
  DeformationJacobian Jd(h, kDof), J_oracle(h, kDof);
  double diff_max = 0.0, diff_sum = 0.0;
  long diff_n = 0;
  for (std::size_t t = 0; t < ch.ticks.size(); ++t) {
    const LoggedTick& lt = ch.ticks[t];
    if (lt.have_deformation && lt.deformation.phase == RunPhase::kFinal) break;
    if (!lt.have_state || !lt.have_points) continue;
    std::string why;
    if (!estimate->accepts(lt.points, &why)) {
      throw std::invalid_argument(describe(spec.file, ": the log's FEATURE_POINTS of tick ", t,
                                           " do not fit the experiment: ", why));
    }
    estimate->step(lt.points, lt.state, J);
    J.tick = lt.points.tick;
    J.header = lt.points.header;
    ++r.updates;
    if (out) out(J);
    if (lt.have_jacobian && lt.jacobian.estimator == name &&
        lt.jacobian.point.rows() == J.point.rows()) {
      const double ref = lt.jacobian.point.norm();
      const double d = (J.point - lt.jacobian.point).norm() / (ref > 0 ? ref : 1.0);
      diff_max = std::max(diff_max, d);
      diff_sum += d;
      ++diff_n;
    }
    rates.update(lt.points.s, lt.state.xdot, spec.period, &lt.points.valid);
    features.evaluate(lt.points.s, J.point, y, Jd);
    m.noalias() = Jd * rates.xdot();
    if (!lt.have_deformation || lt.deformation.ydot.size() != h) continue;
    const DeformationState& d = lt.deformation;
    const bool servo = d.phase != RunPhase::kInit;
    const Vec3 v = lt.have_command ? lt.command.v : Vec3::Zero();
    const TickRecord rec{0.0,         servo ? ServoPhase::kServo : ServoPhase::kInitialisation,
                         lt.state.x,  v,
                         lt.points.s, y,
                         d.dy,        d.ydot,
                         m,           Jd,
                         false,       false};
    TickExtras extras;
    if (servo && lt.have_oracle && lt.oracle.point.rows() == lt.points.s.size()) {
      features.evaluate(lt.points.s, lt.oracle.point, y_oracle, J_oracle);
      extras.J_oracle = &J_oracle;
    }
    acc.add(rec, extras);
  }
  const RunSummary sum = acc.summary(0.0);
  r.jacobian_rel_error = sum.jacobian_rel_error;
  r.flow_rms = sum.flow_rms;
  r.flow_roughness = sum.flow_roughness;
  if (diff_n > 0) {
    r.online_max_difference = diff_max;
    r.online_mean_difference = diff_sum / static_cast<double>(diff_n);
  }
  return r;
}

}  // namespace

std::vector<EstimatorReplay> replayExperiment(
    const RunChannels& channels, const ExperimentSpec& spec,
    const std::vector<std::string>& estimators,
    const std::function<void(const JacobianEstimate&)>& out) {
  DS_REQUIRE(spec.controller.law != LawKind::kAdaptive, spec.file,
             "the adaptive law has no Jacobian estimator to replay (estimator: none)");
  std::vector<EstimatorReplay> results;
  for (const std::string& name : estimators) {
    findEstimator(name);  // throws naming the known ones
    results.push_back(replayOne(channels, spec, name, out));
  }
  return results;
}

}  // namespace deformservo
