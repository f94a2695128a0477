// The vehicle-motion CSV of docs/reference/motion-csv.md (input of `sim --csv` and `eval --csv`):
//   t,f_x,f_y,f_z,w_x,w_y,w_z[,dw_x,dw_y,dw_z][,roll,pitch,yaw][,v_x,v_y,v_z][,steer][,fl_front,fl_rear]
#pragma once

#include <cstddef>
#include <istream>
#include <stdexcept>
#include <string>
#include <vector>

#include "controllers/core/types.hpp"

namespace otolith::vehicle {

/// "FILE:LINE: reason", control bytes of the input escaped (\x1b).
class MotionCsvError : public std::runtime_error {
 public:
  explicit MotionCsvError(const std::string& message);
};

/// The most samples resample() produces (and so what a recording's duration × rate may reach):
/// 2^22, about 70 min at 1000 Hz or 11.6 h at 100 Hz, some 640 MB of samples.
constexpr std::size_t kMaxResampledSamples = std::size_t{1} << 22;

/// Reads and checks a recorded drive: a regular file, header, numbers, strictly increasing t,
/// physically plausible motion. Absent optional columns are zero, except dw_* which is derived
/// from w_* by central differences and then checked like a given value. Throws MotionCsvError
/// naming the line.
std::vector<VehicleSample> read_motion_csv(const std::string& path);
/// The same from a stream; `name` stands for the file in error lines.
std::vector<VehicleSample> read_motion_csv(std::istream& in, const std::string& name);

/// read_motion_csv, then resample at `rate_hz`, refusing (MotionCsvError) a duration × rate
/// beyond kMaxResampledSamples before anything is allocated for it.
std::vector<VehicleSample> load_motion_csv(const std::string& path, double rate_hz);

/// Writes samples with every column of §3.
void write_motion_csv(const std::string& path, const std::vector<VehicleSample>& samples);

/// How many samples resample() would give.
double resampled_count(const std::vector<VehicleSample>& samples, double rate_hz);

/// Linear interpolation onto t = t0, t0 + 1/rate, ... ≤ t_end (samples must have increasing t).
/// Throws std::length_error beyond kMaxResampledSamples.
std::vector<VehicleSample> resample(const std::vector<VehicleSample>& samples, double rate_hz);

}  // namespace otolith::vehicle
