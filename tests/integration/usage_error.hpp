// The real binary given bad arguments: exit 2 and exactly one line on stderr, before anything runs.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "process.hpp"

namespace otolith::testing {

struct Outcome {
  std::optional<int> exit;  ///< nullopt: it hung (a FIFO) or ran on
  std::string stderr_text;
};

inline Outcome run_otolith(const std::vector<std::string>& args, const std::string& tag) {
  ChildProcess p(OTOLITH_BINARY, args, temp_path(tag + ".log"));
  Outcome o;
  o.exit = p.wait(60.0);
  o.stderr_text = p.log();
  return o;
}

/// Exit 2, one line on stderr containing `what`, no control byte in it.
inline void expect_usage_error(const std::vector<std::string>& args, const std::string& tag, const std::string& what) {
  const Outcome o = run_otolith(args, tag);
  EXPECT_EQ(o.exit, std::optional<int>(2)) << o.stderr_text;
  EXPECT_EQ(std::count(o.stderr_text.begin(), o.stderr_text.end(), '\n'), 1) << o.stderr_text;
  EXPECT_NE(o.stderr_text.find(what), std::string::npos) << o.stderr_text;
  for (const char c : o.stderr_text)
    EXPECT_FALSE((static_cast<unsigned char>(c) < 0x20 && c != '\n') || c == 0x7f) << o.stderr_text;
}

}  // namespace otolith::testing
