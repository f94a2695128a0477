// The JSON views of the running server that the API and the stream serve (docs/reference/http-api.md):
// the status (also every stream frame), the configuration with every parameter's spec, the
// presets, a session's listing, the configuration file's backups. Read-only: nothing here
// changes the server.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "controllers/core/parameters.hpp"
#include "server/serve/cueing_server.hpp"

namespace otolith::server::api {

/// The stream frame and GET /api/status.
nlohmann::json status_json(CueingServer& server);
/// GET /api/config: the effective configuration, every algorithm's parameters with their specs.
nlohmann::json config_json(CueingServer& server);
/// Named sets of values per algorithm for the dashboard's preset selector (GET /api/config/presets):
/// {"NAME": [{"name", "description", "values": {"param": value}}]}: "defaults" (every parameter's
/// default), "file" (the values the configuration file on disk gives now) and, for each choice
/// parameter whose name ends in "_preset", one per choice but "custom" (e.g. the MPC's
/// weights_preset: platform | simulation).
nlohmann::json presets_json(CueingServer& server);
/// One parameter: value, default, bounds, unit, description.
nlohmann::json parameter_json(const ParameterSpec& spec, const ParameterValue& value);
/// A JSON value into a ParameterValue for `spec`; throws ParameterError.
ParameterValue parameter_from_json(const ParameterSpec& spec, const nlohmann::json& v);
/// A session as GET /api/sessions lists it.
nlohmann::json session_json(const CueingServer::SessionInfo& s);
/// The configuration file's backups, newest first.
nlohmann::json backups_json(const std::string& file);

}  // namespace otolith::server::api
