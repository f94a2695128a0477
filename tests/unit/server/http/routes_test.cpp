// The HTTP API's route table: every public route of docs/reference/http-api.md is in it, and the
// table's method, access and body limit are what the server enforces for each route.
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <string>

#include "server/http/api.hpp"
#include "server/serve/cueing_server.hpp"

namespace {
namespace http = boost::beast::http;
using otolith::server::CueingServer;
namespace api = otolith::server::api;

constexpr const char* kToken = "route-test-token";

// A server whose real control loop runs without DDS (the fuzz harness's recipe), with a token.
CueingServer& server() {
  static std::unique_ptr<CueingServer> instance = [] {
    char dir[] = "/tmp/otolith-routes-test.XXXXXX";
    if (mkdtemp(dir) == nullptr) std::abort();
    const std::string yaml = std::string("loop:\n  rate_hz: 500\nhttp:\n  listen: \"\"\n  token: ") + kToken +
                             "\n  sessions_dir: " + dir + "\n";
    auto s = std::make_unique<CueingServer>(otolith::server::load_config_from_string(yaml, "routes.yaml", "/"));
    s->start_without_dds();
    return s;
  }();
  return *instance;
}

api::Request request(http::verb method, const std::string& target, const std::string& body = "", bool token = true) {
  api::Request r{method, target, 11};
  r.set(http::field::host, "127.0.0.1:8080");
  if (token) r.set(http::field::authorization, std::string("Bearer ") + kToken);
  r.body() = body;
  r.prepare_payload();
  return r;
}

unsigned status(const api::Request& r) { return api::handle(server(), r).result_int(); }

// A concrete path for a pattern: {id} becomes a session id no session has.
std::string concrete(std::string_view pattern) {
  std::string p(pattern);
  const auto at = p.find("{id}");
  if (at != std::string::npos) p.replace(at, 4, "20990101-000000-none");
  return p;
}

const api::Route* find_route(http::verb method, const std::string& pattern) {
  for (const auto& r : api::routes())
    if (r.method == method && r.pattern == pattern) return &r;
  return nullptr;
}

}  // namespace

// GIVEN the public HTTP interface (docs/reference/http-api.md), listed here by hand
// THEN each of its routes is in the table, changes need the token and reads do not.
TEST(HttpRoutes, EveryPublicRouteIsInTheTableWithItsAccess) {
  struct Public {
    http::verb method;
    const char* pattern;
    api::Access access;
  };
  const Public kPublic[] = {
      {http::verb::get, "/api/status", api::Access::kRead},
      {http::verb::get, "/api/algorithms", api::Access::kRead},
      {http::verb::post, "/api/algorithm", api::Access::kChange},
      {http::verb::get, "/api/config", api::Access::kRead},
      {http::verb::put, "/api/config", api::Access::kChange},
      {http::verb::post, "/api/config/save", api::Access::kChange},
      {http::verb::get, "/api/config/backups", api::Access::kRead},
      {http::verb::post, "/api/config/restore", api::Access::kChange},
      {http::verb::post, "/api/config/undo", api::Access::kChange},
      {http::verb::get, "/api/config/presets", api::Access::kRead},
      {http::verb::get, "/api/markers", api::Access::kRead},
      {http::verb::post, "/api/markers", api::Access::kChange},
      {http::verb::post, "/api/engage", api::Access::kChange},
      {http::verb::post, "/api/park", api::Access::kChange},
      {http::verb::get, "/api/sessions", api::Access::kRead},
      {http::verb::get, "/api/sessions/{id}", api::Access::kRead},
      {http::verb::get, "/api/sessions/{id}/samples.csv", api::Access::kRead},
      {http::verb::get, "/api/sessions/{id}/session.mcap", api::Access::kRead},
      {http::verb::post, "/api/sessions/{id}/notes", api::Access::kChange},
  };
  for (const auto& p : kPublic) {
    const api::Route* route = find_route(p.method, p.pattern);
    ASSERT_NE(route, nullptr) << p.pattern;
    EXPECT_EQ(route->access, p.access) << p.pattern;
  }
  EXPECT_EQ(api::routes().size(), std::size(kPublic)) << "a route the documentation does not list";
}

// GIVEN each route of the table
// WHEN it is asked with a method it does not take, without the token, or with a body beyond its limit
// THEN 405, 401 (changes only) and 413, and a GET route answers HEAD like GET.
TEST(HttpRoutes, TheTablesMethodAccessAndBodyLimitAreEnforced) {
  for (const api::Route& route : api::routes()) {
    const std::string path = concrete(route.pattern);
    SCOPED_TRACE(std::string(route.pattern));
    const http::verb other = route.method == http::verb::get ? http::verb::delete_ : http::verb::get;
    const bool other_route_here = find_route(other, std::string(route.pattern)) != nullptr;
    if (!other_route_here) EXPECT_EQ(status(request(other, path)), 405u);
    if (route.access == api::Access::kChange) EXPECT_EQ(status(request(route.method, path, "{}", false)), 401u);
    EXPECT_EQ(status(request(route.method, path, std::string(route.body_limit + 1, ' '))), 413u);
    if (route.method == http::verb::get) EXPECT_EQ(status(request(http::verb::head, path)), status(request(http::verb::get, path)));
  }
}

// GIVEN paths no route has
// THEN 404 with the path named; and a path with ".." is refused before routing.
TEST(HttpRoutes, UnknownPathsAreNotFoundAndDotDotIsRefused) {
  EXPECT_EQ(status(request(http::verb::get, "/api/nothing")), 404u);
  EXPECT_EQ(status(request(http::verb::get, "/api/sessions/a/b/c")), 404u);
  EXPECT_EQ(status(request(http::verb::get, "/api/status/extra")), 404u);
  EXPECT_EQ(status(request(http::verb::get, "/nothing.js")), 404u);
  EXPECT_EQ(status(request(http::verb::get, "/api/../api/status")), 400u);
  EXPECT_EQ(status(request(http::verb::get, "/api/status?x=1")), 200u);
}
