// `otolith tune` as users run it: bad arguments refused in one line, and a short real run whose
// reported parameters, given to `otolith eval`, score what tune reported. No DDS, no HTTP.
#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "process.hpp"
#include "usage_error.hpp"

using namespace otolith::testing;

namespace {
std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

TEST(Tune, BadArgumentsExitTwoWithOneLineNamingTheProblem) {
  const std::vector<std::string> ok = {"tune", "--algorithm", "classical", "--scenario", "step-brake"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = ok;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  expect_usage_error(ok, "t-noparams", "--parameters P[,P...] is required");
  expect_usage_error({"tune", "--parameters", "tilt_scale"}, "t-noalg", "--algorithm NAME is required");
  expect_usage_error(with({"--parameters", "magic_gain"}), "t-unknown", "--parameters: magic_gain: unknown parameter");
  expect_usage_error(with({"--parameters", "tilt_scale[5]"}), "t-index", "tilt_scale[5]: index 5 is out of range");
  expect_usage_error(with({"--parameters", "tilt_scale", "--method", "newton"}), "t-method",
                     "unknown --method 'newton'");
  expect_usage_error(with({"--parameters", "tilt_scale", "--max-evaluations", "0"}), "t-max",
                     "--max-evaluations must be");
  expect_usage_error(with({"--parameters", "tilt_scale", "--max-evaluations", "2.5"}), "t-max2", "whole number");
  expect_usage_error({"tune", "--algorithm", "classical", "--parameters", "tilt_scale", "--scenario", "nowhere"},
                     "t-scen", "unknown scenario 'nowhere'");
  expect_usage_error({"tune", "--algorithm", "classical,mpc", "--parameters", "tilt_scale"}, "t-two",
                     "takes one algorithm");
  expect_usage_error({"tune", "--algorithm", "magic", "--parameters", "tilt_scale"}, "t-alg",
                     "unknown algorithm 'magic'");
  expect_usage_error(with({"--parameters", "tilt_scale", "--out", "/nonexistent-dir/x.yaml"}), "t-out",
                     "--out /nonexistent-dir/x.yaml: cannot be written");
  expect_usage_error(with({"--parameters", "tilt_scale", "--bogus"}), "t-bogus", "unknown argument '--bogus'");
  // The MPC's weights do nothing under a preset (the shipped default is custom): refused with the way out.
  expect_usage_error({"tune", "--algorithm", "mpc:weights_preset=platform", "--parameters", "q_weights[3]",
                      "--scenario", "step-brake"},
                     "t-mpc", "use --algorithm mpc:weights_preset=custom");
}

TEST(Tune, TheReportedParametersGiveTheReportedScoreInEval) {
  const std::string out = temp_path("tuned.yaml");
  const std::string scenario = "thesis-lane-change-brake";
  ChildProcess p(OTOLITH_BINARY,
                 {"tune", "--algorithm", "classical", "--parameters", "translation_scale[1],tilt_scale[1]",
                  "--scenario", scenario, "--max-evaluations", "8", "--out", out},
                 temp_path("tune-run.log"));
  ASSERT_EQ(p.wait(300.0), std::optional<int>(0)) << p.log();
  const std::string table = read_file(temp_path("tune-run.log") + ".out");
  EXPECT_NE(table.find("geometric mean"), std::string::npos) << table;
  // One progress line per evaluation on stderr.
  const std::string log = p.log();
  for (const char* n : {"    1", "    8"}) EXPECT_NE(log.find(std::string("\n") + n), std::string::npos) << log;

  const std::string yaml = read_file(out);
  const YAML::Node fragment = YAML::Load(yaml)["classical"];
  ASSERT_TRUE(fragment.IsMap()) << yaml;
  ASSERT_EQ(fragment["translation_scale"].size(), 3u);
  ASSERT_EQ(fragment["tilt_scale"].size(), 2u);
  // The score tune reports for the drive, from the fragment's comment.
  std::string comment = yaml;  // the comment's lines joined
  for (std::size_t at; (at = comment.find("\n  # ")) != std::string::npos;) comment.replace(at, 5, " ");
  const std::string key = "per drive: " + scenario + " ";
  const auto at = comment.find(key);
  ASSERT_NE(at, std::string::npos) << yaml;
  const double reported = std::stod(comment.substr(at + key.size()));

  // The values as written: a list as a/b/c; by element name (a tilt pair, its order changed) as
  // roll=a/pitch=b, the command line's form of the mapping.
  auto joined = [](const YAML::Node& vector) {
    std::string s;
    for (const auto& x : vector)
      s += (s.empty() ? "" : "/") +
           (vector.IsMap() ? x.first.Scalar() + "=" + x.second.Scalar() : static_cast<const YAML::Node&>(x).Scalar());
    return s;
  };
  EXPECT_TRUE(fragment["tilt_scale"].IsMap()) << yaml;
  ChildProcess eval(OTOLITH_BINARY,
                    {"eval", "--scenario", scenario, "--json", "--algorithm",
                     "classical:translation_scale=" + joined(fragment["translation_scale"]) +
                         ":tilt_scale=" + joined(fragment["tilt_scale"])},
                    temp_path("tune-eval.log"));
  ASSERT_EQ(eval.wait(120.0), std::optional<int>(0)) << eval.log();
  const auto json = nlohmann::json::parse(read_file(temp_path("tune-eval.log") + ".out"));
  const auto& r = json["results"][0];
  EXPECT_NEAR(r["felt_score"].get<double>(), reported, 1e-8 * reported);
  EXPECT_EQ(r["violations"].get<int>(), 0);
}
