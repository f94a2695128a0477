// Bad files and arguments (issue 9, item 6), through the real binary: each gives exit 2 and exactly
// one line on stderr, before anything starts (no DDS participant, no run). DDS domains 140-159 and
// HTTP ports 18240-18259 are this file's.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>

#include "dds_harness.hpp"
#include "process.hpp"
#include "usage_error.hpp"

using namespace otolith::testing;

namespace {
bool exists(const std::string& path) {
  return access(path.c_str(), F_OK) == 0;
}

const std::string kCsvHeader = "t,f_x,f_y,f_z,w_x,w_y,w_z\n";
}  // namespace

// Before: ":99999" listened on port 34463 and ":abc" exited 1 with "stoi" after DDS had started.
TEST(BadInput, AnInvalidListenAddressInTheConfigStopsServeBeforeDds) {
  const std::string big = test_config(140, "http:\n  listen: \"127.0.0.1:99999\"\n");
  expect_usage_error({"serve", "--config", big}, "listen140", big + ":6:");
  expect_usage_error({"serve", "--config", big}, "listen140b", "http.listen: the port 99999 must be in 1..65535");
  const std::string text = test_config(141, "http:\n  listen: \"127.0.0.1:abc\"\n");
  expect_usage_error({"serve", "--config", text}, "listen141", "http.listen: the port 'abc' must be an integer");
}

TEST(BadInput, AnInvalidHttpOptionIsAUsageError) {
  const std::string config = test_config(142);
  expect_usage_error({"serve", "--config", config, "--http", "127.0.0.1:99999"}, "http142", "--http 127.0.0.1:99999");
  expect_usage_error({"serve", "--config", config, "--http", "127.0.0.1:x"}, "http142b", "must be an integer");
  expect_usage_error({"serve", "--config", config, "--http", "nohost"}, "http142c", "must be HOST:PORT");
}

// Before: a directory gave exit 1, a FIFO blocked serve forever in open().
TEST(BadInput, ADirectoryOrFifoAsConfigIsRefusedWithoutBlocking) {
  const std::string dir = temp_path("config-dir");
  ASSERT_EQ(mkdir(dir.c_str(), 0700), 0);
  expect_usage_error({"serve", "--config", dir}, "dir143", "is a directory");
  expect_usage_error({"eval", "--scenario", "slalom", "--algorithm", "classical", "--config", dir}, "dir143e",
                     "is a directory");
  const std::string fifo = temp_path("config-fifo");
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  expect_usage_error({"serve", "--config", fifo}, "fifo143", "is not a regular file");
  expect_usage_error({"sim", "--scenario", "slalom", "--config", fifo}, "fifo143s", "is not a regular file");
  unlink(fifo.c_str());
  rmdir(dir.c_str());
}

TEST(BadInput, DuplicateKeysAndEmptyTopicsInTheConfigAreRefused) {
  const std::string dup = test_config(144, "loop:\n  rate_hz: 100\n  rate_hz: 1000\n");
  expect_usage_error({"serve", "--config", dup}, "dup144", "loop.rate_hz: duplicate key");
  const std::string empty =
      write_temp_file("empty-topic.yaml", "dds:\n  domain: 145\n  topics:\n    vehicle_state: \"\"\n");
  expect_usage_error({"serve", "--config", empty}, "topic145", empty + ":4:");
  expect_usage_error({"serve", "--config", empty}, "topic145b", "dds.topics.vehicle_state: must not be empty");
}

// Before: this 58-byte file made eval and sim allocate until the machine ran out of memory.
TEST(BadInput, AHugeDurationTimesRateIsRefusedBeforeResampling) {
  const std::string csv = write_temp_file("long.csv", kCsvHeader + "0,0,0,-9.8,0,0,0\n1e6,0,0,-9.8,0,0,0\n");
  expect_usage_error({"eval", "--csv", csv, "--algorithm", "classical"}, "long-eval", "allowed");
  expect_usage_error({"sim", "--csv", csv, "--config", test_config(146)}, "long-sim", "more than the 4194304 allowed");
}

TEST(BadInput, CsvErrorsAreOneEscapedLine) {
  const std::string csv = write_temp_file("ctl.csv", "t,f_x,f_y,f_z,w_x,w_y,w_z,\x1b]0;owned\x07\n");
  expect_usage_error({"eval", "--csv", csv, "--algorithm", "classical"}, "ctl", "unknown column '\\x1b]0;owned\\x07'");
  const std::string derived = write_temp_file("dw.csv", kCsvHeader + "0,0,0,-9.8,0,0,0\n0.01,0,0,-9.8,0,0,5\n");
  expect_usage_error({"eval", "--csv", derived, "--algorithm", "classical"}, "dw",
                     "dw.csv:2: physically implausible: angular acceleration derived from w_*");
}

// Before: '' ran nothing and exited 0; 'classical,' silently dropped the empty name.
TEST(BadInput, AnEmptyAlgorithmListOrNameIsAUsageError) {
  expect_usage_error({"eval", "--scenario", "slalom", "--algorithm", ""}, "alg1", "needs at least one name");
  expect_usage_error({"eval", "--scenario", "slalom", "--algorithm", ","}, "alg2", "has an empty name");
  expect_usage_error({"eval", "--scenario", "slalom", "--algorithm", "classical,"}, "alg3", "has an empty name");
  expect_usage_error({"eval", "--scenario", "slalom", "--algorithm", ",classical"}, "alg4", "has an empty name");
}

// Before: the run went first and the write failed after it (exit 1), the other outputs written.
TEST(BadInput, UnwritableEvalOutputsAreRefusedBeforeTheRun) {
  const std::string missing_dir = temp_path("no-such-dir") + "/out";
  const std::string samples = temp_path("samples-ok.csv");
  expect_usage_error({"eval", "--scenario", "step-brake", "--algorithm", "classical", "--samples-out", samples,
                      "--report", missing_dir + "/r.html"},
                     "out1", "--report " + missing_dir + "/r.html: cannot be written: no directory");
  EXPECT_FALSE(exists(samples)) << "the run went ahead";
  const std::string dir = temp_path("out-dir");
  ASSERT_EQ(mkdir(dir.c_str(), 0700), 0);
  expect_usage_error({"eval", "--scenario", "step-brake", "--algorithm", "classical", "--samples-out", dir}, "out2",
                     "--samples-out " + dir + ": is a directory");
  expect_usage_error({"eval", "--scenario", "step-brake", "--algorithm", "mpc", "--dump-qp", missing_dir + "/q.jsonl"},
                     "out3", "--dump-qp");
  expect_usage_error(
      {"eval", "--scenario", "step-brake", "--algorithm", "classical", "--samples-out", samples, "--report", samples},
      "out4", "the same file as --samples-out");
  rmdir(dir.c_str());
}
