// The washouts' tilt-coordination limits, declared once for the classical, adaptive and optimal
// washouts (docs/design/classical.md#vector-order, docs/design/canal-guard.md): the rate,
// angle and acceleration limits of the roll and pitch tilt and the canal guard's felt-rate fraction.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "controllers/core/parameters.hpp"
#include "controllers/platform/workspace.hpp"

namespace otolith::washout {

/// tilt_rate_limit_deg_s, tilt_angle_limit_deg, tilt_acceleration_limit_deg_s2 (each a (roll, pitch)
/// pair) and tilt_felt_rate_fraction: the parameters every washout declares.
const std::vector<ParameterSpec>& tilt_block_specs();

/// The washouts' (roll, pitch) pairs were (pitch, roll) until 2026-12-24: ParameterSpec::old_order
/// of each (a list of unequal values in YAML or on the command line is refused).
extern const char* const kOldOrder;

/// The (roll, pitch) parameter `name` in the washouts' channel order: [0] pitch, driven by f_x;
/// [1] roll, driven by f_y (f_x = ẍ + gθ, f_y = ÿ − gφ [T eq. 3.14]).
std::array<double, 2> tilt_channels(const ParameterValues& values, const std::string& name);

/// One tilt axis' limits in SI units, already within the platform's.
struct TiltAxisLimits {
  double rate = 0.0;          ///< [rad/s] the configured rate limit, at most the platform's velocity limit
  double acceleration = 0.0;  ///< [rad/s²] at most the platform's acceleration limit
  double angle_min = 0.0;     ///< [rad] −angle limit, at least the platform's lower position limit
  double angle_max = 0.0;     ///< [rad] +angle limit, at most the platform's upper position limit
};

/// The tilt block's values: each axis' limits and the canal guard's fraction.
struct TiltBlock {
  TiltAxisLimits roll, pitch;
  double felt_rate_fraction = 0.0;
};

/// The tilt block of `values` (resolved against specs that include tilt_block_specs()) within the
/// platform's `limits`.
TiltBlock tilt_block(const ParameterValues& values, const platform::WorkspaceLimits& limits);

}  // namespace otolith::washout
