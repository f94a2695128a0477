// The HTTP side's pure rules: Host and Origin admission, the bearer token, JSON text from user
// bytes, and the http section's new fields (the real server is tested in http_hardening_test).
#include <gtest/gtest.h>

#include "controllers/core/text_input.hpp"

#include <unistd.h>

#include <fstream>

#include "server/config/server_config.hpp"
#include "server/http/api.hpp"
#include "tests/common/scratch_path.hpp"

using namespace otolith::server;
namespace http = boost::beast::http;

namespace {
api::Request request(http::verb method, const std::string& host, const std::string& origin = "") {
  api::Request r{method, "/api/algorithm", 11};
  if (!host.empty()) r.set(http::field::host, host);
  if (!origin.empty()) r.set(http::field::origin, origin);
  return r;
}
unsigned refused(const HttpSettings& s, const std::string& listen, const api::Request& r) {
  const auto answer = api::admission(s, listen, r);
  return answer ? answer->result_int() : 0u;
}
std::string write_config(const std::string& text) {
  const std::string path = otolith::testing::scratch_path("config.yaml");
  std::ofstream(path) << text;
  return path;
}
}  // namespace

TEST(HttpSecurity, HostMustBeTheListenAddressOrAConfiguredName) {
  HttpSettings s;
  s.allowed_hosts = {"rig.local", "proxy.example:8443"};
  const std::string listen = "127.0.0.1:8080";
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "127.0.0.1:8080")), 0u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "localhost:8080")), 0u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "LOCALHOST:8080")), 0u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "[::1]:8080")), 0u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "rig.local")), 0u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "rig.local:8080")), 0u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "proxy.example:8443")), 0u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "127.0.0.1")), 421u);  // port 80 ≠ 8080
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "127.0.0.1:8081")), 421u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "evil.example:8080")), 421u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "proxy.example")), 421u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "")), 421u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "127.0.0.1:8080:1")), 421u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "\xff:8080")), 421u);
  // A wildcard listen: any IP literal with the port (a browser sends one only when asked to), no names.
  EXPECT_EQ(refused(s, "0.0.0.0:8080", request(http::verb::get, "192.168.1.20:8080")), 0u);
  EXPECT_EQ(refused(s, "0.0.0.0:8080", request(http::verb::get, "attacker.example:8080")), 421u);
  // A named listen address.
  EXPECT_EQ(refused(s, "10.0.0.5:80", request(http::verb::get, "10.0.0.5")), 0u);
  EXPECT_EQ(refused(s, "10.0.0.5:80", request(http::verb::get, "localhost")), 421u);
}

TEST(HttpSecurity, StateChangesAndUpgradesNeedTheDashboardsOwnOriginOrAConfiguredOne) {
  HttpSettings s;
  s.allowed_origins = {"https://rig.example"};
  const std::string listen = "127.0.0.1:8080";
  EXPECT_EQ(refused(s, listen, request(http::verb::post, "127.0.0.1:8080")), 0u);  // no Origin: curl
  EXPECT_EQ(refused(s, listen, request(http::verb::post, "127.0.0.1:8080", "http://127.0.0.1:8080")), 0u);
  EXPECT_EQ(refused(s, listen, request(http::verb::put, "localhost:8080", "http://localhost:8080")), 0u);
  EXPECT_EQ(refused(s, listen, request(http::verb::post, "127.0.0.1:8080", "https://rig.example")), 0u);
  EXPECT_EQ(refused(s, listen, request(http::verb::post, "127.0.0.1:8080", "http://evil.example")), 403u);
  EXPECT_EQ(refused(s, listen, request(http::verb::put, "127.0.0.1:8080", "http://localhost:8080")), 403u);
  EXPECT_EQ(refused(s, listen, request(http::verb::post, "127.0.0.1:8080", "null")), 403u);
  EXPECT_EQ(refused(s, listen, request(http::verb::delete_, "127.0.0.1:8080", "http://evil.example")), 403u);
  EXPECT_EQ(refused(s, listen, request(http::verb::get, "127.0.0.1:8080", "http://evil.example")), 0u);
  auto upgrade = request(http::verb::get, "127.0.0.1:8080", "http://evil.example");
  upgrade.set(http::field::upgrade, "websocket");
  upgrade.set(http::field::connection, "Upgrade");
  EXPECT_EQ(refused(s, listen, upgrade), 403u);
  upgrade.set(http::field::origin, "http://127.0.0.1:8080");
  EXPECT_EQ(refused(s, listen, upgrade), 0u);
}

TEST(HttpSecurity, BearerSchemeIsCaseInsensitiveAndTheTokenExact) {
  EXPECT_TRUE(api::bearer_matches("Bearer s3cret", "s3cret"));
  EXPECT_TRUE(api::bearer_matches("bearer s3cret", "s3cret"));
  EXPECT_TRUE(api::bearer_matches("BEARER   s3cret", "s3cret"));
  EXPECT_FALSE(api::bearer_matches("Bearer s3cre", "s3cret"));
  EXPECT_FALSE(api::bearer_matches("Bearer s3cretX", "s3cret"));
  EXPECT_FALSE(api::bearer_matches("Bearer S3CRET", "s3cret"));
  EXPECT_FALSE(api::bearer_matches("Basic s3cret", "s3cret"));
  EXPECT_FALSE(api::bearer_matches("Bearer", "s3cret"));
  EXPECT_FALSE(api::bearer_matches("Bearer ", "s3cret"));
  EXPECT_FALSE(api::bearer_matches("s3cret", "s3cret"));
}

TEST(HttpSecurity, JsonTextOfInvalidUtf8NeverThrows) {
  const nlohmann::json j = {{"error", std::string("not found: /\xff\xc3\x28")}};
  EXPECT_THROW(static_cast<void>(j.dump()), nlohmann::json::type_error);  // what crashed the server
  std::string text;
  EXPECT_NO_THROW(text = api::json_text(j));
  EXPECT_FALSE(nlohmann::json::parse(text, nullptr, false).is_discarded()) << text;
  EXPECT_EQ(otolith::printable("a\x1b[2J\xff"), "a\\x1b[2J\\xff");
}

TEST(HttpSecurity, TheNewHttpFieldsAreValidated) {
  auto error = [](const std::string& yaml) -> std::string {
    try {
      load_config(write_config(yaml));
      return "";
    } catch (const ConfigError& e) {
      return e.field() + ": " + e.what();
    }
  };
  EXPECT_EQ(error("http:\n  max_connections: 8\n  max_websocket_clients: 8\n  allowed_hosts: [rig.local]\n"
                  "  allowed_origins: [\"https://rig.example:8443\"]\n"),
            "");
  EXPECT_EQ(error("http:\n  max_connections: 0\n").rfind("http.max_connections", 0), 0u);
  EXPECT_EQ(error("http:\n  max_connections: 4\n  max_websocket_clients: 5\n").rfind("http.max_websocket_clients", 0),
            0u);
  EXPECT_EQ(error("http:\n  allowed_origins: [\"https://rig.example/\"]\n").rfind("http.allowed_origins", 0), 0u);
  EXPECT_EQ(error("http:\n  allowed_origins: rig.example\n").rfind("http.allowed_origins", 0), 0u);
  EXPECT_EQ(error("http:\n  allowed_hosts: [\"a b\"]\n").rfind("http.allowed_hosts", 0), 0u);
  const std::string open = error("http:\n  listen: 0.0.0.0:8080\n");
  EXPECT_EQ(open.rfind("http.token", 0), 0u) << open;
  EXPECT_NE(open.find("allow_unauthenticated"), std::string::npos) << open;
  EXPECT_EQ(error("http:\n  listen: 0.0.0.0:8080\n  token: t\n"), "");
  EXPECT_EQ(error("http:\n  listen: 0.0.0.0:8080\n  allow_unauthenticated: true\n"), "");
  EXPECT_EQ(error("http:\n  listen: localhost:8080\n"), "");
  EXPECT_EQ(error("http:\n  listen: \"[::1]:8080\"\n"), "");
}
