// The vehicle-motion CSV of interfaces.md §3 (input of `sim --csv` and `eval --csv`):
//   t,f_x,f_y,f_z,w_x,w_y,w_z[,dw_x,dw_y,dw_z][,roll,pitch,yaw][,v_x,v_y,v_z][,steer][,fl_front,fl_rear]
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "controllers/core/types.hpp"

namespace otolith::vehicle {

/// "FILE:LINE: reason".
class MotionCsvError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads and checks a recorded drive: header, numbers, strictly increasing t, physically plausible
/// motion. Absent optional columns are zero, except dw_* which is derived from w_* by central
/// differences. Throws MotionCsvError naming the line.
std::vector<VehicleSample> read_motion_csv(const std::string& path);

/// Writes samples with every column of §3.
void write_motion_csv(const std::string& path, const std::vector<VehicleSample>& samples);

/// Linear interpolation onto t = t0, t0 + 1/rate, ... ≤ t_end (samples must have increasing t).
std::vector<VehicleSample> resample(const std::vector<VehicleSample>& samples, double rate_hz);

}  // namespace otolith::vehicle
