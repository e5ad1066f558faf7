// Where the shared real meshes and robots are, for tests that use them.
#pragma once

#include <string>

namespace safehull::test {

/// ../shared/data beside the project, or $SAFEHULL_SHARED_DATA; empty when absent.
std::string shared_data();

/// Path under shared_data(); the test is skipped (with a message) when the data is absent.
/// Use as: `auto path = shared_path("meshes/bunny/bunny.obj"); if (path.empty()) return;`
std::string shared_path(const std::string& relative);

}  // namespace safehull::test
