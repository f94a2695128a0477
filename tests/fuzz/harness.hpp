// The fuzz targets' bodies, shared by the libFuzzer entry points (fuzz_*.cpp) and the unit test
// that replays every input kept in tests/fuzz/regressions/TARGET/ (tests/unit/fuzz/fuzz_regression_test.cpp).
// Each returns normally for any input; a finding is an exception out of it, a crash or a sanitizer
// report.
#pragma once

#include <boost/beast/http.hpp>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include "controllers/core/vehicle_sample_check.hpp"
#include "controllers/vehicle/motion_csv.hpp"
#include "server/config/server_config.hpp"
#include "server/http/api.hpp"
#include "server/inputs/bridge/game_telemetry.hpp"
#include "server/serve/cueing_server.hpp"

namespace otolith::fuzz {

/// The CSV reader from raw bytes, then the resampler at the server's default rate. Only a
/// MotionCsvError may come out of the reader (caught here).
inline void motion_csv(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const auto samples = vehicle::read_motion_csv(in, "fuzz.csv");
    // What load_motion_csv does, with a bound small enough that a run stays fast.
    if (vehicle::resampled_count(samples, 100.0) <= 100000.0) (void)vehicle::resample(samples, 100.0);
  } catch (const vehicle::MotionCsvError&) {
  }
}

/// The YAML loader from raw bytes (load_config_from_string, which load_config uses), every
/// algorithm's configure() included. Only a ConfigError may come out (caught here).
inline void config(const std::uint8_t* data, std::size_t size) {
  if (size > 64 * 1024) return;  // a configuration is small; keep each run short
  try {
    (void)server::load_config_from_string(std::string(reinterpret_cast<const char*>(data), size), "fuzz.yaml",
                                          "/nonexistent-fuzz-base");
  } catch (const server::ConfigError&) {
  }
}

/// One server for every input: its real control loop runs without DDS at 500 Hz, so POST
/// /api/algorithm is confirmed by the loop within a period or two (no faked timeout).
inline server::CueingServer& http_server() {
  static std::unique_ptr<server::CueingServer> instance = [] {
    char dir[] = "/tmp/otolith-fuzz-sessions.XXXXXX";
    if (mkdtemp(dir) == nullptr) std::abort();
    const std::string yaml = std::string("loop:\n  rate_hz: 500\nhttp:\n  listen: \"\"\n  sessions_dir: ") + dir + "\n";
    auto s = std::make_unique<server::CueingServer>(server::load_config_from_string(yaml, "fuzz.yaml", "/"));
    s->start_without_dds();
    return s;
  }();
  return *instance;
}

/// The bytes as a connection's request, parsed as http_server.cpp parses it (Beast's
/// request_parser, body limit 64 KiB); a complete request goes to api::handle and its response is
/// serialized. Returns the response, or nothing when the parser refused the bytes.
inline std::optional<server::api::Response> http_api(const std::uint8_t* data, std::size_t size) {
  namespace http = boost::beast::http;
  http::request_parser<http::string_body> parser;
  parser.body_limit(64 * 1024);
  parser.eager(true);
  boost::beast::error_code ec;
  std::size_t offset = 0;
  while (!parser.is_done() && offset < size) {
    const std::size_t used = parser.put(boost::asio::buffer(data + offset, size - offset), ec);
    offset += used;
    if (ec == http::error::need_more) {
      if (used == 0) break;
      ec = {};
      continue;
    }
    if (ec) return std::nullopt;  // the server answers 400/413 or closes; nothing reaches the API
  }
  if (!parser.is_done()) {
    parser.put_eof(ec);
    if (ec || !parser.is_done()) return std::nullopt;
  }
  server::api::Reply reply = server::api::handle(http_server(), parser.get());
  // Work the HTTP server runs on its file thread runs here (a file reply's body is streamed there).
  server::api::Response response = reply.later ? reply.later() : std::move(reply.response);
  std::ostringstream wire;
  wire << response;
  return response;
}

/// `otolith bridge`'s gate on arbitrary datagrams: the first byte picks the protocol and the sender,
/// the rest is split into datagrams at each 0xFF 0x00 pair (so a run sees sequences: timelines,
/// takeovers, pauses). Whatever comes in, a published sample is finite and plausible.
inline void game_telemetry(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return;
  const auto protocol = (data[0] & 1) ? server::bridge::GameProtocol::kForza : server::bridge::GameProtocol::kBeamNg;
  server::bridge::TelemetryFollower follower(protocol, {});
  std::size_t begin = 1;
  std::int64_t now = 0;
  for (std::size_t i = 1; i <= size; ++i) {
    const bool end = i == size || (i + 1 < size && data[i] == 0xFF && data[i + 1] == 0x00);
    if (!end) continue;
    VehicleSample sample;
    const auto source = static_cast<server::bridge::SourceKey>((data[0] >> 1) & 3);
    now += 16'000'000;
    if (follower.accept(data + begin, i - begin, source, now, sample) == server::bridge::PacketVerdict::kPublished &&
        implausibility(sample) != nullptr)
      std::abort();
    begin = i + 2;  // past the separator (at most size)
    ++i;
  }
}

}  // namespace otolith::fuzz
