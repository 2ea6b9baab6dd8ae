#pragma once
// `deformservo run` embedded: an experiment's four components (system/experiment.hpp) in one
// process, deterministically, in the per-tick order of components.hpp. Each tick is recorded
// once (RunChannels, and run.lcmlog through a Recorder); the summary, the trace and the plots
// are made from those channels by outputsFromChannels, the rule `deformservo report` and the
// multi-process run apply to a log; the video is written as the run goes (RunVideo).

#include <deformservo/runner/runner.hpp>

namespace deformservo {

/// Runs one experiment (not a comparison) into options.out_dir, with its progress, live view
/// and stop request (RunOptions). ok: the law converged below small_val (feed-forward: ran its
/// course), with a healthy plant and no non-finite command. Throws runner::Interrupted when
/// options.stop is set: run.lcmlog, trace.csv and summary.json then hold the ticks until then.
/// Throws std::runtime_error when an output cannot be written, std::invalid_argument on a spec
/// the components reject.
runner::RunOutcome runExperiment(const runner::ExperimentSpec& spec,
                                 const runner::RunOptions& options);

}  // namespace deformservo
