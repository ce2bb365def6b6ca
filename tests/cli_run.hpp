// Runs a command line in a shell, stdout and stderr together: its exit status and output, for
// the tests of the command-line tools (tests/gateway/cli_run.hpp, tests/devio).
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace inclino::testutil {

struct Run {
  int status = -1;  // the exit status; -1 when it did not exit normally or did not start
  std::string out;
};

inline Run run_shell(const std::string& command) {
  Run r;
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

}  // namespace inclino::testutil
