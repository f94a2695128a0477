#include "server/main/info_commands.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "controllers/platform/reach.hpp"
#include "controllers/registry/algorithm_registry.hpp"
#include "controllers/vehicle/motion_csv.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "server/cli/command_line.hpp"
#include "server/config/server_config.hpp"
#include "server/inputs/motion_source.hpp"

namespace otolith::server {

namespace {
// "KEY=NUMBER,KEY=NUMBER" (any subset of the keys), each pair handed to `set`, which returns false
// for an unknown key.
template <typename Set>
void parse_key_numbers(const std::string& option, const std::string& text, const char* keys, Set&& set) {
  std::size_t at = 0;
  while (at < text.size()) {
    const std::size_t comma = std::min(text.find(',', at), text.size());
    const std::string item = text.substr(at, comma - at);
    const std::size_t eq = item.find('=');
    char* end = nullptr;
    const std::string key = eq == std::string::npos ? item : item.substr(0, eq);
    const std::string value = eq == std::string::npos ? "" : item.substr(eq + 1);
    const double x = std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(x))
      throw UsageError("otolith scenarios: " + option + " '" + text + "': '" + item + "' is not KEY=NUMBER");
    if (!set(key, x)) throw UsageError("otolith scenarios: " + option + ": unknown key '" + key + "' (" + keys + ")");
    at = comma + 1;
  }
}

// "speed=1.1,reaction=0.3,noise=0.005,seed=2" (any subset).
vehicle::DriverVariation parse_driver(const std::string& text) {
  vehicle::DriverVariation v;
  parse_key_numbers("--driver", text, "speed, reaction, noise, seed", [&](const std::string& key, double x) {
    if (key == "speed")
      v.speed_scale = x;
    else if (key == "reaction")
      v.reaction_delay_s = x;
    else if (key == "noise")
      v.steering_noise_rad = x;
    else if (key == "seed")
      v.seed = static_cast<std::uint64_t>(std::max(0.0, x));
    else
      return false;
    return true;
  });
  return v;
}

// "brake_lag=0.15,engine_lag=0.3" (any subset).
vehicle::CarVariation parse_car(const std::string& text) {
  vehicle::CarVariation v;
  parse_key_numbers("--car", text, "brake_lag, engine_lag", [&](const std::string& key, double x) {
    if (key == "brake_lag")
      v.brake_lag_s = x;
    else if (key == "engine_lag")
      v.engine_lag_s = x;
    else
      return false;
    return true;
  });
  return v;
}
}  // namespace

int run_scenarios(const std::vector<std::string>& args) {
  const std::vector<OptionSpec> specs = {
      {"--write", true, "NAME: write this scenario as a motion CSV (docs/reference/motion-csv.md) to --out"},
      {"--out", true, "the CSV file --write writes"},
      {"--rate", true, "its sample rate [Hz] (default 100)"},
      {"--driver", true,
       "driven by another driver: speed=SCALE,reaction=DELAY_S,noise=RAD,seed=N (a lap for route memory)"},
      {"--car", true,
       "in another car: brake_lag=S,engine_lag=S, its pedals' first-order lags (a real car's: 0.15 and 0.3; "
       "the built-in drives have none)"},
      {"--help", false, "this text"}};
  const ParsedOptions o = parse_options("scenarios", args, specs);
  if (o.has("--help")) {
    std::cout << usage_text("otolith scenarios [--write NAME --out FILE.csv [--rate HZ] [--driver SPEC] [--car SPEC]]",
                            specs)
              << "\nLists the built-in scenarios, or writes one as a recorded drive (docs/guide/route-memory.md).\n";
    return 0;
  }
  if (o.has("--write") || o.has("--out") || o.has("--driver") || o.has("--car") || o.has("--rate")) {
    if (!o.has("--write") || !o.has("--out"))
      throw UsageError("otolith scenarios: --write NAME and --out FILE.csv go together");
    check_scenario("scenarios", o.get("--write"));
    const double rate = number_option("scenarios", o, "--rate", 100.0, 1.0, 10000.0);
    const vehicle::DriverVariation driver =
        o.has("--driver") ? parse_driver(o.get("--driver")) : vehicle::DriverVariation{};
    const vehicle::CarVariation car = o.has("--car") ? parse_car(o.get("--car")) : vehicle::CarVariation{};
    std::vector<VehicleSample> motion;
    try {
      motion = vehicle::generate_scenario(o.get("--write"), rate, driver, car);
      vehicle::write_motion_csv(o.get("--out"), motion);
    } catch (const std::exception& e) {
      throw UsageError(std::string("otolith scenarios: ") + e.what());
    }
    std::fprintf(stderr, "otolith scenarios: %s: %zu samples at %g Hz to %s\n", o.get("--write").c_str(), motion.size(),
                 rate, o.get("--out").c_str());
    return 0;
  }
  for (const auto& s : vehicle::builtin_scenarios())
    std::printf("%-38s %5.0f s  %s\n", s.name.c_str(), s.duration_s, s.description.c_str());
  return 0;
}

int run_algorithms(const std::vector<std::string>& args) {
  const ParsedOptions o = parse_options("algorithms", args, {{"--help", false, "this text"}});
  if (o.has("--help")) {
    std::cout << "usage: otolith algorithms\n\nLists the motion-cueing algorithms.\n";
    return 0;
  }
  for (const auto& n : cueing::algorithm_names())
    std::printf("%-12s %s\n", n.c_str(), std::string(cueing::algorithm_description(n)).c_str());
  return 0;
}

int run_kinematics(const std::vector<std::string>& args, const std::string& default_config) {
  const std::vector<OptionSpec> specs = {{"--config", true, "configuration file (default: " + default_config + ")"},
                                         {"--help", false, "this text"}};
  const ParsedOptions o = parse_options("kinematics", args, specs);
  if (o.has("--help")) {
    std::cout << usage_text("otolith kinematics [--config FILE]", specs)
              << "\nPrints the hexapod of platform.kinematics, its single-DOF reach next to the box of\n"
                 "platform.limits, and the box's tightest corner.\n";
    return 0;
  }
  const ServerConfig c = load_config(o.get("--config", default_config));
  const kinematics::HexapodGeometry& g = c.context.hexapod;
  const platform::WorkspaceLimits& box = c.context.limits;
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  std::printf("configuration: %s\nworkspace: %s\n\n", c.source_file.c_str(),
              platform::workspace_mode_name(c.context.workspace));
  std::printf("leg  base joint [m]              platform joint [m]          neutral length [m]\n");
  const kinematics::Vec6 neutral = kinematics::leg_lengths(g, kinematics::Vec6::Zero());
  for (std::size_t i = 0; i < kinematics::kLegCount; ++i) {
    const Vec3& b = g.base_joints_m[i];
    const Vec3& p = g.platform_joints_m[i];
    std::printf("%-4zu (%6.3f, %6.3f, %6.3f)    (%6.3f, %6.3f, %6.3f)    %.4f\n", i + 1, b.x(), b.y(), b.z(), p.x(),
                p.y(), p.z(), neutral(static_cast<Eigen::Index>(i)));
  }
  const kinematics::ActuatorLimits& a = g.actuator;
  std::printf("base to platform [m]: (%.3f, %.3f, %.3f)\n", g.base_to_platform_m.x(), g.base_to_platform_m.y(),
              g.base_to_platform_m.z());
  std::printf("actuator: length %.4f .. %.4f m (stroke %.4f m), speed %.3f m/s, acceleration %.3f m/s^2\n",
              a.min_length_m, a.max_length_m, a.max_length_m - a.min_length_m, a.velocity_m_s, a.acceleration_m_s2);
  std::printf("Jacobian condition at neutral: %.2f\n\n", kinematics::jacobian_condition(g, kinematics::Vec6::Zero()));
  std::printf("single-DOF reach (others at neutral; until a leg meets its stroke) vs the box:\n");
  std::printf("dof    reach -        reach +        box -          box +\n");
  for (std::size_t d = 0; d < kDofCount; ++d) {
    const bool rot = d >= 3;
    const double scale = rot ? kDeg : 1.0;
    const char* unit = rot ? "deg" : "m";
    const double cap = rot ? 1.5 : 3.0;
    const double lo = platform::single_dof_reach(g, static_cast<Dof>(d), -1, cap);
    const double hi = platform::single_dof_reach(g, static_cast<Dof>(d), +1, cap);
    std::printf("%-6s %8.3f %-4s  %8.3f %-4s  %8.3f %-4s  %8.3f %-4s%s\n", kDofNames[d], -lo * scale, unit, hi * scale,
                unit, box.dof[d].position_min * scale, unit, box.dof[d].position_max * scale, unit,
                (lo >= cap || hi >= cap) ? "  (reach capped at the search limit)" : "");
  }
  const platform::CornerReport corner = platform::tightest_corner(g, box);
  std::printf("\nbox's tightest corner (of 64): x %.3f y %.3f z %.3f m, roll %.1f pitch %.1f yaw %.1f deg\n",
              corner.pose(0), corner.pose(1), corner.pose(2), corner.pose(3) * kDeg, corner.pose(4) * kDeg,
              corner.pose(5) * kDeg);
  std::printf("  leg %zu, %.2f %% of the stroke from its %s end%s\n", corner.margin.leg + 1,
              100.0 * corner.margin.fraction, corner.margin.at_max ? "extended" : "retracted",
              corner.margin.fraction < 0 ? " (OUTSIDE: the box is not inside the legs' reach)" : "");
  const platform::RateNeed need = platform::box_rate_need(g, box);
  std::printf(
      "box rates mapped to the legs (worst corner): speed %.3f m/s, acceleration %.3f m/s^2 (limits %.3f, %.3f)\n",
      need.velocity_m_s, need.acceleration_m_s2, a.velocity_m_s, a.acceleration_m_s2);
  return 0;
}

}  // namespace otolith::server
