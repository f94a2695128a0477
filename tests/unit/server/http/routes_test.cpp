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

unsigned status(const api::Request& r) {
  return api::handle(server(), r).response.result_int();
}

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
      {http::verb::post, "/api/input/follow", api::Access::kChange},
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
    if (route.method == http::verb::get)
      EXPECT_EQ(status(request(http::verb::head, path)), status(request(http::verb::get, path)));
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

// GIVEN the embedded dashboard files (web/build.mjs: compressed at build time)
// WHEN they are asked for with and without Accept-Encoding, and again with their ETag
// THEN brotli or gzip as accepted (identity otherwise), Vary and an ETag per encoding, and 304
// without a body when If-None-Match names the ETag.
TEST(HttpRoutes, DashboardFilesAreServedPrecompressedWithEtags) {
  auto get = [](const std::string& target, const std::string& accept, const std::string& etag = "") {
    api::Request r = request(http::verb::get, target, "", false);
    if (!accept.empty()) r.set(http::field::accept_encoding, accept);
    if (!etag.empty()) r.set(http::field::if_none_match, etag);
    return api::handle(server(), r).response;
  };
  for (const std::string target : {"/", "/app.js", "/style.css", "/view3d.js"}) {
    SCOPED_TRACE(target);
    const auto plain = get(target, "");
    ASSERT_EQ(plain.result_int(), 200u);
    EXPECT_EQ(plain.count(http::field::content_encoding), 0u);
    const auto gzip = get(target, "gzip, deflate");
    ASSERT_EQ(gzip.result_int(), 200u);
    EXPECT_EQ(gzip[http::field::content_encoding], "gzip");
    ASSERT_GE(gzip.body().size(), 2u);
    EXPECT_EQ(static_cast<unsigned char>(gzip.body()[0]), 0x1fu);  // the gzip magic number
    EXPECT_EQ(static_cast<unsigned char>(gzip.body()[1]), 0x8bu);
    const auto br = get(target, "gzip, deflate, br, zstd");
    EXPECT_EQ(br[http::field::content_encoding], "br");
    EXPECT_EQ(get(target, "br;q=0, gzip")[http::field::content_encoding], "gzip");
    EXPECT_EQ(get(target, "*")[http::field::content_encoding], "br");
    // Compressed: smaller than the file itself (all of these are text).
    EXPECT_LT(br.body().size(), plain.body().size());
    EXPECT_LT(gzip.body().size(), plain.body().size());
    for (const auto* res : {&plain, &gzip, &br}) {
      EXPECT_EQ((*res)[http::field::vary], "Accept-Encoding");
      EXPECT_EQ((*res)[http::field::cache_control], "no-cache");
    }
    const std::string etag_plain(plain[http::field::etag]), etag_gzip(gzip[http::field::etag]),
        etag_br(br[http::field::etag]);
    EXPECT_NE(etag_plain, etag_gzip);
    EXPECT_NE(etag_gzip, etag_br);
    const auto again = get(target, "gzip, deflate, br", etag_br);
    EXPECT_EQ(again.result_int(), 304u);
    EXPECT_TRUE(again.body().empty());
    EXPECT_EQ(get(target, "gzip", etag_br).result_int(), 200u) << "another encoding's ETag does not match";
  }
  const auto html = get("/", "");
  EXPECT_EQ(html.body().rfind("<!doctype html>", 0), 0u);
  EXPECT_NE(html.body().find("/app.js"), std::string::npos);
  EXPECT_EQ(get("/index.html", "")[http::field::etag], html[http::field::etag]);
}
