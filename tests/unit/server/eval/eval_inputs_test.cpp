// The command line's algorithm items (server/eval/eval_inputs): NAME:param=value[:param=value…].
#include <gtest/gtest.h>

#include "controllers/mpc/mpc_cueing.hpp"
#include "server/cli/command_line.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"

using namespace otolith;
using namespace otolith::server;

namespace {
int reference_method_of(const std::string& item) {
  const auto algorithm = configured_choice("eval", default_config(), parse_choice("eval", item));
  const auto* mpc = dynamic_cast<const mpc::MpcCueing*>(algorithm.get());
  if (mpc == nullptr) throw std::logic_error("not the MPC");
  return mpc->reference_method();
}
}  // namespace

// A choice whose values are digits (the MPC's reference_method 1, 2, 3) is taken as the choice it
// names. It used to be parsed as a number only, leaving the choice empty: "reference_method: must
// be one of 1, 2, 3, preview (got '')" for the header's own example.
TEST(EvalInputs, AChoiceWrittenAsADigitIsThatChoice) {
  EXPECT_EQ(reference_method_of("mpc:reference_method=2"), 2);
  EXPECT_EQ(reference_method_of("mpc:reference_method=3:terminal_weight=0.5"), 3);
  EXPECT_EQ(reference_method_of("mpc:reference_method=preview"), 4);
  EXPECT_EQ(reference_method_of("mpc"), 1);  // the built-in default (config/otolith.yaml ships 2)
}

// Numbers, vectors and booleans still read as numbers next to it, and a choice that is not one of
// the list is still refused by name.
TEST(EvalInputs, NumbersVectorsAndBooleansAreNumbersAndABadChoiceIsNamed) {
  const AlgorithmChoice c = parse_choice("eval", "mpc:terminal_weight=0.5:tilt_rate_limit_deg_s=2/3:leg_rows=all");
  EXPECT_EQ(c.overrides.at("terminal_weight").numbers, std::vector<double>{0.5});
  EXPECT_EQ(c.overrides.at("tilt_rate_limit_deg_s").numbers, (std::vector<double>{2.0, 3.0}));
  EXPECT_EQ(c.overrides.at("leg_rows").choice, "all");
  EXPECT_TRUE(c.overrides.at("leg_rows").numbers.empty());
  // (parsed only: no algorithm has a boolean parameter today)
  EXPECT_EQ(parse_choice("eval", "classical:flag=true").overrides.at("flag").numbers, std::vector<double>{1.0});
  try {
    reference_method_of("mpc:reference_method=7");
    FAIL() << "reference_method=7 was accepted";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("reference_method: must be one of 1, 2, 3, preview (got '7')"),
              std::string::npos)
        << e.what();
  }
}

// eval recognises gap_closed's two oracles among the requested algorithms by their configuration,
// not their label: the same resolved parameters are the same oracle whatever the order or a
// default spelled out; anything else is another algorithm (and the reference is evaluated apart).
TEST(EvalInputs, TheGapReferencesAreRecognisedByConfigurationNotByLabel) {
  const ServerConfig& c = default_config();
  const AlgorithmChoice rules = rules_oracle_choice(), free = free_oracle_choice();
  EXPECT_TRUE(same_configuration(
      c, parse_choice("eval", "oracle:vertical_tilt_fraction=0.9:rotation_felt_fraction=0.9"), rules));
  EXPECT_TRUE(same_configuration(c, parse_choice("eval", "oracle:margin=0.005"), free));
  EXPECT_FALSE(same_configuration(
      c, parse_choice("eval", "oracle:rotation_felt_fraction=0.8:vertical_tilt_fraction=0.9"), rules));
  EXPECT_FALSE(same_configuration(c, parse_choice("eval", "oracle:rotation_relinearizations=0"), free));
  EXPECT_FALSE(same_configuration(c, rules, free));
  EXPECT_FALSE(same_configuration(c, parse_choice("eval", "oracle:rotation_felt_fraction=2"), rules));  // out of range
  EXPECT_TRUE(
      same_configuration(c, parse_choice("eval", "classical"), parse_choice("eval", "classical:tilt_scale=0.6/0.6")));
  EXPECT_FALSE(same_configuration(c, parse_choice("eval", "classical"),
                                  parse_choice("eval", "classical:tilt_scale=roll=0.5/pitch=0.6")));
  EXPECT_FALSE(same_configuration(c, parse_choice("eval", "classical"), free));
}

// Issue 27: a vector's elements by name on the command line (roll=0.5/pitch=0.6, any order), and a
// list of unequal values refused for the washouts' tilt pairs, whose order changed from (pitch, roll)
// to (roll, pitch) on 2026-12-24: it could mean either. The MPC's pair, always (roll, pitch), and a
// list of equal values are taken as they are.
TEST(EvalInputs, VectorElementsByNameAndTheOldTiltOrderRefused) {
  EXPECT_EQ(parse_choice("eval", "classical:tilt_scale=pitch=0.6/roll=0.5").overrides.at("tilt_scale").numbers,
            (std::vector<double>{0.5, 0.6}));
  EXPECT_EQ(parse_choice("eval", "classical:tilt_scale=0.4/0.4").overrides.at("tilt_scale").numbers,
            (std::vector<double>{0.4, 0.4}));
  EXPECT_EQ(parse_choice("eval", "mpc:tilt_rate_limit_deg_s=3/3.6").overrides.at("tilt_rate_limit_deg_s").numbers,
            (std::vector<double>{3.0, 3.6}));
  auto refused = [](const std::string& text) {
    try {
      parse_choice("eval", text);
    } catch (const UsageError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string old = refused("classical:tilt_scale=0.5/0.6");
  EXPECT_NE(old.find("otolith eval: 'tilt_scale=0.5/0.6' in 'classical:tilt_scale=0.5/0.6': the order is (roll, "
                     "pitch) now, (pitch, roll) until 2026-12-24"),
            std::string::npos)
      << old;
  EXPECT_NE(old.find("roll=…/pitch=… on the command line"), std::string::npos) << old;
  EXPECT_NE(refused("optimal:tilt_weight=roll=1/yaw=2").find("no element 'yaw' (elements: roll, pitch)"),
            std::string::npos);
  EXPECT_NE(refused("optimal:tilt_weight=roll=1").find("element 'pitch' missing"), std::string::npos);
  EXPECT_NE(refused("optimal:tilt_weight=roll=1/0.5").find("give every element by name or none"), std::string::npos);
}
