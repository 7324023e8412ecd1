// Runs the armcap binary for the tests of tests/pipeline: exit code, stdout and stderr, each
// captured in a file (so neither is a terminal, as under a script or CI).
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace armcap::test {

inline const std::string kArmcap = std::string(ARMCAP_BINARY_DIR) + "/daemon/armcap/armcap";

struct CommandRun {
  int exitCode = -1;
  std::string out, err;
};

inline std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// Runs `armcap ARGS`, capturing stdout and stderr into files of the work directory.
inline CommandRun armcap(const std::string& args, const std::filesystem::path& work) {
  const std::filesystem::path out = work / "stdout.txt", err = work / "stderr.txt";
  const std::string command = kArmcap + " " + args + " > " + out.string() + " 2> " + err.string();
  const int status = std::system(command.c_str());
  CommandRun r;
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

// A fresh, empty scratch directory for one test.
inline std::filesystem::path workDir(const std::string& name) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("armcap-test-process-" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace armcap::test
