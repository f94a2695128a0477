// Every input the fuzzers found a problem with (tests/fuzz/regressions/TARGET/) and every seed
// (tests/fuzz/corpus/TARGET/), replayed through the fuzz targets' own bodies (tests/fuzz/harness.hpp)
// in the ordinary build: none may throw, and every API response must be well-formed.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <vector>

#include "tests/fuzz/harness.hpp"

namespace {
namespace fs = std::filesystem;

std::vector<std::pair<std::string, std::string>> inputs(const std::string& target) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const char* kind : {"corpus", "regressions"}) {
    const fs::path dir = fs::path(OTOLITH_SOURCE_DIR) / "tests" / "fuzz" / kind / target;
    if (!fs::is_directory(dir)) continue;
    for (const auto& entry : fs::directory_iterator(dir)) {
      std::ifstream in(entry.path(), std::ios::binary);
      out.emplace_back(entry.path().string(), std::string(std::istreambuf_iterator<char>(in), {}));
    }
  }
  return out;
}

const std::uint8_t* bytes(const std::string& s) {
  return reinterpret_cast<const std::uint8_t*>(s.data());
}

void expect_well_formed(const otolith::server::api::Response& r, const std::string& what) {
  EXPECT_GE(r.result_int(), 200u) << what;
  EXPECT_LT(r.result_int(), 600u) << what;
  if (r[boost::beast::http::field::content_type].find("json") != boost::beast::string_view::npos)
    EXPECT_TRUE(nlohmann::json::accept(r.body())) << what << ": " << r.body();
}
}  // namespace

TEST(FuzzRegression, MotionCsvInputsAreHandled) {
  const auto all = inputs("motion_csv");
  EXPECT_GE(all.size(), 5u);
  for (const auto& [name, data] : all) EXPECT_NO_THROW(otolith::fuzz::motion_csv(bytes(data), data.size())) << name;
}

TEST(FuzzRegression, ConfigInputsAreHandled) {
  const auto all = inputs("config");
  EXPECT_GE(all.size(), 5u);
  for (const auto& [name, data] : all) EXPECT_NO_THROW(otolith::fuzz::config(bytes(data), data.size())) << name;
}

TEST(FuzzRegression, GameTelemetryInputsAreHandled) {
  const auto all = inputs("game_telemetry");
  EXPECT_GE(all.size(), 5u);
  for (const auto& [name, data] : all) EXPECT_NO_THROW(otolith::fuzz::game_telemetry(bytes(data), data.size())) << name;
}

TEST(FuzzRegression, HttpApiInputsAreHandled) {
  const auto all = inputs("http_api");
  EXPECT_GE(all.size(), 5u);
  for (const auto& [name, data] : all) {
    std::optional<otolith::server::api::Response> r;
    EXPECT_NO_THROW(r = otolith::fuzz::http_api(bytes(data), data.size())) << name;
    if (r) expect_well_formed(*r, name);
  }
}

// Found by otolith_fuzz_http_api within seconds: a byte that is not UTF-8 in the path went into
// the 404's JSON, whose dump() threw (type_error 316): out of api::handle, the HTTP thread, the
// process. Now it is replaced (U+FFFD) and the answer is an ordinary 404.
TEST(FuzzRegression, ANonUtf8PathGetsAnOrdinary404) {
  for (const std::string request :
       {std::string("GET /\xff HTTP/1.1\r\n\r\n"), std::string("GET /api/\xc3 HTTP/1.1\r\n\r\n"),
        std::string("GET /api/sessions/\xfe\xff/samples.csv HTTP/1.1\r\n\r\n")}) {
    std::optional<otolith::server::api::Response> r;
    ASSERT_NO_THROW(r = otolith::fuzz::http_api(bytes(request), request.size())) << request;
    ASSERT_TRUE(r.has_value()) << "Beast refused " << request;
    EXPECT_EQ(r->result_int(), 404u);
    expect_well_formed(*r, request);
  }
}
