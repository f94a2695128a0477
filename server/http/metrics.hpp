// GET /metrics: the Prometheus text exposition of the running server (docs/reference/http-api.md).
#pragma once

#include <string>

#include "server/serve/cueing_server.hpp"

namespace otolith::server::api {

std::string metrics_text(CueingServer& server);

}  // namespace otolith::server::api
