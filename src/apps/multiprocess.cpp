#include "multiprocess.hpp"

#include <stdexcept>

namespace deformservo::runner {

RunOutcome runMultiprocess(const ExperimentSpec& spec, const RunOptions&, const std::string&) {
  throw std::invalid_argument(spec.file + ": --multiprocess is not available for this experiment");
}

}  // namespace deformservo::runner
