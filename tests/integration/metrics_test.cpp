// GET /metrics as Prometheus reads it: otolith_input_age_seconds has no sample before the first
// vehicle sample (it was -1, which a rule such as `otolith_input_age_seconds < 0.2` read as fresh
// input), then the age of the newest one. Every sample line is "name[{labels}] value" with a value
// that parses as a number. Domain 169, port 18469.
#include <gtest/gtest.h>

#include <cstdlib>
#include <sstream>

#include "dds_harness.hpp"
#include "http_client.hpp"

using namespace otolith::testing;

namespace {

/// The samples of a Prometheus text exposition: series (name and labels) -> value. Fails the test
/// on a line that is neither a comment nor "series value".
std::map<std::string, double> samples(const std::string& text) {
  std::map<std::string, double> out;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto space = line.rfind(' ');
    EXPECT_NE(space, std::string::npos) << line;
    if (space == std::string::npos) continue;
    const std::string value = line.substr(space + 1);
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    EXPECT_TRUE(end != value.c_str() && *end == '\0') << line;
    out[line.substr(0, space)] = v;
  }
  return out;
}

}  // namespace

TEST(Metrics, InputAgeIsAbsentBeforeTheFirstSampleThenItsAge) {
  const int domain = 169, port = 18469;
  Server s(domain, port);
  const std::string before = get(port, "/metrics").body;
  const auto idle = samples(before);
  ASSERT_TRUE(idle.count("otolith_ticks_total")) << before;
  EXPECT_EQ(idle.count("otolith_input_age_seconds"), 0u) << before;                     // no sample: no age
  EXPECT_NE(before.find("# TYPE otolith_input_age_seconds gauge"), std::string::npos);  // the metric is still declared

  ChildProcess sim(OTOLITH_BINARY, {"sim", "--scenario", "slalom", "--loop", "--config", s.config},
                   temp_path("metrics-sim169.log"));
  std::map<std::string, double> live;
  ASSERT_TRUE(wait_until(
      [&] {
        live = samples(get(port, "/metrics").body);
        return live.count("otolith_input_age_seconds") &&
               live["otolith_input_samples_total{outcome=\"accepted\"}"] > 50;
      },
      20.0))
      << s.process.log();
  // The simulator publishes at 100 Hz: the newest sample is younger than the input timeout (0.1 s)
  // or the server would have parked; a scrape on a loaded machine may add a little.
  EXPECT_GE(live["otolith_input_age_seconds"], 0.0);
  EXPECT_LT(live["otolith_input_age_seconds"], 0.5);
  sim.signal(SIGTERM);
  sim.wait(10.0);
}
