// Runs inclino-gateway (INCLINO_GATEWAY_BIN, set by tests/gateway/CMakeLists.txt) with `args` in
// a shell, stdout and stderr together: the exit status and the output, for the CLI tests.
#pragma once

#include <string>

#include "tests/cli_run.hpp"

namespace inclino::gateway::test {

using Run = testutil::Run;

inline Run run(const std::string& args) {
  return testutil::run_shell(std::string(INCLINO_GATEWAY_BIN) + " " + args);
}

}  // namespace inclino::gateway::test
