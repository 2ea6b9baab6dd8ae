#pragma once
// `deformservo run --multiprocess`: the experiment on the four LCM processes (deformservo-launch
// over udpm), its log turned into the same outputs as an embedded run.

#include <string>

#include <deformservo/runner/runner.hpp>

namespace deformservo::runner {

/// Throws std::invalid_argument naming the key when the experiment uses something the
/// processes do not run.
RunOutcome runMultiprocess(const ExperimentSpec& spec, const RunOptions& options,
                           const std::string& bin_dir);

}  // namespace deformservo::runner
