#pragma once
// `deformservo run --multiprocess`: the experiment on the four LCM processes (deformservo-launch
// over udpm), its log turned into the same outputs as an embedded run.

#include <stdexcept>
#include <string>

#include <deformservo/runner/runner.hpp>

namespace deformservo::runner {

/// Runs deformservo-launch (from bin_dir) in lockstep (options.realtime: in real time) on
/// options.lcm_url with the sim
/// recording options.out_dir/run.lcmlog, then writes the embedded run's outputs from that log
/// (outputsFromChannels: the video rendered from the log, jacobian_rel_error from the ORACLE
/// channel). Throws std::invalid_argument naming the key when the experiment uses something
/// the processes do not run (requireComponentLaw; a comparison runs member by member),
/// std::runtime_error when the launcher fails.
RunOutcome runMultiprocess(const ExperimentSpec& spec, const RunOptions& options,
                           const std::string& bin_dir);

/// One member of a comparison on the processes: the processes read an experiment file, so the
/// member (the base file with its overrides and the command line's, without `compare`) is
/// written to <options.out_dir>/experiment.yaml first and run from there.
RunOutcome runMemberMultiprocess(const ExperimentSpec& member, const RunOptions& options,
                                 const std::string& bin_dir);

}  // namespace deformservo::runner
