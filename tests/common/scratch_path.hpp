// A file or directory name of the running test's own under ::testing::TempDir(), removed with
// everything under it when the test program ends.
//
// Why: ctest runs every test in its own process, all sharing TempDir(), so a name must carry the
// test's name and the process id; and a test must not leave its files behind (the session recorder
// tests alone used to leave a directory per run in /tmp).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <mutex>
#include <string>
#include <system_error>
#include <vector>

namespace otolith::testing {

namespace scratch_detail {
struct Registry {
  std::mutex mutex;
  std::vector<std::string> paths;
};
inline Registry& registry() {
  static Registry r;
  return r;
}
class Cleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    auto& r = registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    for (const auto& p : r.paths) {
      std::error_code ignored;
      std::filesystem::remove_all(p, ignored);
    }
    r.paths.clear();
  }
};
// gtest_main runs the environments registered before main(): one per program (an inline variable).
inline ::testing::Environment* const kCleanup = ::testing::AddGlobalTestEnvironment(new Cleanup);
}  // namespace scratch_detail

/// TempDir()/SUITE.TEST.PID.NAME, nothing there yet (removed if an earlier run left it), removed
/// again when the program ends.
inline std::string scratch_path(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string path = ::testing::TempDir() +
                           (info ? std::string(info->test_suite_name()) + "." + info->name() : "global") + "." +
                           std::to_string(getpid()) + "." + name;
  std::error_code ignored;
  std::filesystem::remove_all(path, ignored);
  auto& r = scratch_detail::registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.paths.push_back(path);
  return path;
}

}  // namespace otolith::testing
