#pragma once

#include <string>
#include <vector>

namespace otolith::server {

/// `otolith eval (--scenario NAME | --csv FILE) --algorithm a[,b,…] [--config FILE] [--json]
///  [--samples-out FILE.csv] [--report FILE.html]`. Returns the exit code; throws UsageError,
/// ConfigError, MotionCsvError for the caller to report.
int run_eval(const std::vector<std::string>& args, const std::string& default_config);

}  // namespace otolith::server
