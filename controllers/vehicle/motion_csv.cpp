#include "controllers/vehicle/motion_csv.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>

#include "controllers/core/text_input.hpp"
#include "controllers/core/vehicle_sample_check.hpp"

namespace otolith::vehicle {
namespace {
const std::array<const char*, 24> kColumns = {
    "t", "f_x", "f_y", "f_z", "w_x", "w_y", "w_z", "dw_x", "dw_y", "dw_z", "roll", "pitch", "yaw", "v_x", "v_y", "v_z",
    "steer", "fl_front", "fl_rear",
    // The driver's inputs (DriverInput): with any of them, every row has them.
    "throttle", "brake", "steering_wheel", "steering_wheel_rate", nullptr};
constexpr std::size_t kColumnCount = 23;
constexpr std::size_t kFirstDriverColumn = 19;

double* field(VehicleSample& s, std::size_t column) {
  switch (column) {
    case 0:
      return &s.t;
    case 1:
    case 2:
    case 3:
      return &s.specific_force(static_cast<Eigen::Index>(column - 1));
    case 4:
    case 5:
    case 6:
      return &s.angular_velocity(static_cast<Eigen::Index>(column - 4));
    case 7:
    case 8:
    case 9:
      return &s.angular_acceleration(static_cast<Eigen::Index>(column - 7));
    case 10:
    case 11:
    case 12:
      return &s.euler(static_cast<Eigen::Index>(column - 10));
    case 13:
    case 14:
    case 15:
      return &s.velocity(static_cast<Eigen::Index>(column - 13));
    case 16:
      return &s.steering_angle;
    case 17:
      return &s.longitudinal_force_front;
    case 18:
      return &s.longitudinal_force_rear;
    case 19:
      return &s.driver.throttle;
    case 20:
      return &s.driver.brake;
    case 21:
      return &s.driver.steering_wheel_angle;
    default:
      return &s.driver.steering_wheel_rate;
  }
}

double field(const VehicleSample& s, std::size_t column) {
  return *field(const_cast<VehicleSample&>(s), column);  // read-only use of the accessor
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}
}  // namespace

MotionCsvError::MotionCsvError(const std::string& message) : std::runtime_error(printable(message)) {}

std::vector<VehicleSample> read_motion_csv(const std::string& path) {
  if (const char* why = unreadable_file_reason(path)) throw MotionCsvError(path + ": " + why);
  std::ifstream in(path);
  if (!in) throw MotionCsvError(path + ": cannot be read");
  return read_motion_csv(in, path);
}

std::vector<VehicleSample> read_motion_csv(std::istream& in, const std::string& path) {
  auto fail = [&](std::size_t line, const std::string& reason) {
    throw MotionCsvError(path + ":" + std::to_string(line) + ": " + reason);
  };
  std::string line;
  std::size_t line_number = 0;
  std::vector<std::size_t> column_of_cell;
  bool has_dw = false, has_driver = false;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") != std::string::npos) break;
  }
  if (line_number == 0 || line.find_first_not_of(" \t\r") == std::string::npos) fail(1, "empty file (no header)");
  {
    std::map<std::string, std::size_t> seen;
    for (const auto& name : split(line)) {
      std::size_t c = 0;
      while (c < kColumnCount && name != kColumns[c]) ++c;
      if (c == kColumnCount) fail(line_number, "unknown column '" + name + "'");
      if (seen.count(name)) fail(line_number, "duplicate column '" + name + "'");
      seen[name] = c;
      column_of_cell.push_back(c);
      has_dw = has_dw || (c >= 7 && c <= 9);
      has_driver = has_driver || c >= kFirstDriverColumn;
    }
    for (std::size_t c = 0; c < 7; ++c)
      if (!seen.count(kColumns[c])) fail(line_number, std::string("missing required column '") + kColumns[c] + "'");
  }
  std::vector<VehicleSample> samples;
  std::vector<std::size_t> lines;  // the line of each sample
  while (std::getline(in, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto cells = split(line);
    if (cells.size() != column_of_cell.size())
      fail(line_number,
           "expected " + std::to_string(column_of_cell.size()) + " fields, got " + std::to_string(cells.size()));
    VehicleSample s;
    s.specific_force.setZero();
    s.driver.valid = has_driver;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      const char* begin = cells[i].c_str();
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(begin, &end);
      // ERANGE on underflow (a subnormal such as the 1.6e-308 `otolith scenarios --write` once wrote)
      // still gives a finite value: only an overflow is refused.
      const bool overflow = errno == ERANGE && std::abs(v) == HUGE_VAL;
      if (cells[i].empty() || end != begin + cells[i].size() || overflow || !std::isfinite(v))
        fail(line_number,
             "field '" + std::string(kColumns[column_of_cell[i]]) + "' is not a finite number: '" + cells[i] + "'");
      *field(s, column_of_cell[i]) = v;
    }
    if (!samples.empty() && !(s.t > samples.back().t))
      fail(line_number, "t must be strictly increasing (" + std::to_string(s.t) + " after " +
                            std::to_string(samples.back().t) + ")");
    if (const char* why = implausibility(s)) fail(line_number, std::string("physically implausible: ") + why);
    samples.push_back(s);
    lines.push_back(line_number);
  }
  if (samples.size() < 2) fail(line_number, "needs at least two samples");
  if (!has_dw) {
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const std::size_t a = k == 0 ? 0 : k - 1, b = k + 1 == samples.size() ? k : k + 1;
      samples[k].angular_acceleration =
          (samples[b].angular_velocity - samples[a].angular_velocity) / (samples[b].t - samples[a].t);
      // Derived, so checked like a given value (the same bounds as the server's input gate).
      if (implausibility(samples[k]) != nullptr)
        fail(lines[k], "physically implausible: angular acceleration derived from w_* beyond bounds");
    }
  }
  return samples;
}

void write_motion_csv(const std::string& path, const std::vector<VehicleSample>& samples) {
  std::ofstream out(path);
  if (!out) throw MotionCsvError(path + ": cannot be written");
  bool driver = !samples.empty();
  for (const VehicleSample& s : samples) driver = driver && s.driver.valid;
  const std::size_t columns = driver ? kColumnCount : kFirstDriverColumn;
  for (std::size_t c = 0; c < columns; ++c) out << (c ? "," : "") << kColumns[c];
  out << '\n' << std::setprecision(17);
  for (const VehicleSample& s : samples) {
    for (std::size_t c = 0; c < columns; ++c) out << (c ? "," : "") << field(s, c);
    out << '\n';
  }
}

std::vector<VehicleSample> load_motion_csv(const std::string& path, double rate_hz) {
  const std::vector<VehicleSample> samples = read_motion_csv(path);
  const double count = resampled_count(samples, rate_hz);
  if (!(count <= static_cast<double>(kMaxResampledSamples))) {
    std::ostringstream s;
    s << path << ": " << samples.back().t - samples.front().t << " s at " << rate_hz << " Hz would be " << count
      << " samples, more than the " << kMaxResampledSamples << " allowed ("
      << static_cast<double>(kMaxResampledSamples) / rate_hz << " s at this rate)";
    throw MotionCsvError(s.str());
  }
  return resample(samples, rate_hz);
}

double resampled_count(const std::vector<VehicleSample>& in, double rate_hz) {
  if (in.empty() || !(rate_hz > 0)) return 0.0;
  return std::floor((in.back().t - in.front().t) * rate_hz + 1e-9) + 1.0;
}

std::vector<VehicleSample> resample(const std::vector<VehicleSample>& in, double rate_hz) {
  std::vector<VehicleSample> out;
  if (in.empty() || !(rate_hz > 0)) return out;
  const double count = resampled_count(in, rate_hz);
  if (!(count <= static_cast<double>(kMaxResampledSamples)))
    throw std::length_error("resample: " + std::to_string(count) + " samples, more than " +
                            std::to_string(kMaxResampledSamples));
  out.reserve(static_cast<std::size_t>(count) + 1);
  const double t0 = in.front().t, t_end = in.back().t;
  std::size_t j = 0;
  for (std::size_t k = 0;; ++k) {
    const double t = t0 + static_cast<double>(k) / rate_hz;
    if (t > t_end + 1e-12) break;
    while (j + 2 < in.size() && in[j + 1].t < t) ++j;
    const VehicleSample& a = in[j];
    const VehicleSample& b = in[std::min(j + 1, in.size() - 1)];
    const double span = b.t - a.t;
    const double w = span > 0 ? std::clamp((t - a.t) / span, 0.0, 1.0) : 0.0;
    VehicleSample s;
    for (std::size_t c = 0; c < kColumnCount; ++c) *field(s, c) = (1 - w) * field(a, c) + w * field(b, c);
    s.driver.valid = a.driver.valid && b.driver.valid;
    s.t = t;
    out.push_back(s);
  }
  return out;
}

}  // namespace otolith::vehicle
