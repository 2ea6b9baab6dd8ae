#pragma once
// A directory of the current test's own: ctest runs a file's tests in parallel, and several
// write the same file names.

#include <string>

namespace deformservo::testing {

/// `<tmp>/<group>/<test name><suffix>`, emptied; not created (the runs create their own).
std::string testOutDir(const std::string& group, const std::string& suffix = "");

}  // namespace deformservo::testing
