// The dashboard's files as embedded at build time by web/build.mjs (bundled and minified by
// esbuild, compressed with gzip and brotli at build time): each with its identity, gzip and
// brotli bytes and an ETag of its content. GET / is index.html.
#pragma once

#include <cstddef>
#include <string_view>

namespace otolith::server::assets {

struct Bytes {
  const char* data;
  std::size_t size;
  std::string_view view() const { return {data, size}; }
};

struct DashboardAsset {
  std::string_view path;  ///< "/", "/app.js", …
  const char* type;       ///< Content-Type
  const char* etag;       ///< a hash of the identity bytes (without quotes)
  Bytes identity, gzip, brotli;
};

extern const DashboardAsset kDashboardAssets[];
extern const std::size_t kDashboardAssetCount;

}  // namespace otolith::server::assets
