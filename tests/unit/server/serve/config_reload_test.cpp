// What a SIGHUP reload reports as changed: the leaves that differ between two YAML texts.
#include <gtest/gtest.h>

#include "server/serve/config_reload.hpp"

using otolith::server::yaml_differences;
using V = std::vector<std::string>;

TEST(YamlDifferences, NamesEveryChangedAddedOrRemovedLeafAndSkipsWhatIsAppliedAtRunTime) {
  const std::string before = "dds:\n  domain: 3\n  topics: {vehicle_state: a}\nloop:\n  rate_hz: 100\nalgorithm: mpc\n";
  EXPECT_EQ(yaml_differences(before, before), V{});
  // A changed scalar, an added section (its leaves named), a removed key, a skipped top-level key.
  const std::string after =
      "dds:\n  domain: 4\nloop:\n  rate_hz: 100\nhttp:\n  listen: ''\n  token: x\nalgorithm: classical\n";
  EXPECT_EQ(yaml_differences(before, after, {"algorithm", "algorithms"}),
            (V{"dds.domain", "dds.topics.vehicle_state", "http.listen", "http.token"}));
  // Sequences compare as a whole; a type change is a change.
  EXPECT_EQ(yaml_differences("a: [1, 2]\nb: 1\n", "a: [1, 3]\nb: {c: 1}\n"), (V{"a", "b"}));
  // Comments and formatting are not changes.
  EXPECT_EQ(yaml_differences("a:   1 # one\n", "a: 1\n"), V{});
}
