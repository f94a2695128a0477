// Child processes for integration tests: the real `otolith` binary, started with posix_spawn,
// stderr to a file, always reaped (SIGKILL on destruction if still running).
#pragma once

#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace otolith::testing {

class ChildProcess {
 public:
  ChildProcess(const std::string& program, const std::vector<std::string>& args, const std::string& log_path);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  void signal(int sig) const;
  /// Exit code if it exits within timeout_s (−signal if killed by one); nullopt otherwise.
  std::optional<int> wait(double timeout_s);
  bool running();
  std::string log() const;
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  std::optional<int> status_;
  std::string log_path_;
};

/// Path of a fresh file in the test's temporary directory.
std::string temp_path(const std::string& name);
/// Writes `text` to a fresh temporary file and returns its path.
std::string write_temp_file(const std::string& name, const std::string& text);

}  // namespace otolith::testing
