// Runs the advshield program built alongside the tests and captures its output.
#pragma once

#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <string>

namespace advshield::testing {

struct CliResult {
  int exit_code = -1;
  std::string out;  ///< stdout
  std::string err;  ///< stderr
};

/// Runs `ADVSHIELD_CLI_PATH args` through the shell; stdout and stderr captured separately.
inline CliResult RunCli(const std::string& args) {
  static int counter = 0;
  const std::string err_file = "/tmp/advshield_cli_test_" + std::to_string(getpid()) + "_" + std::to_string(counter++);
  const std::string cmd = std::string(ADVSHIELD_CLI_PATH) + " " + args + " 2>" + err_file;
  CliResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (FILE* f = fopen(err_file.c_str(), "r")) {
    while ((n = fread(buf.data(), 1, buf.size(), f)) > 0) r.err.append(buf.data(), n);
    fclose(f);
  }
  std::remove(err_file.c_str());
  return r;
}

}  // namespace advshield::testing
