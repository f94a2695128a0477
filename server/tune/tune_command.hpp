#pragma once

#include <string>
#include <vector>

namespace otolith::server {

/// `otolith tune --algorithm NAME[:param=value...] --parameters p1,p2[3],... [--scenario S[,S...]]
///  [--csv F[,F...]] [--config FILE] [--max-evaluations N] [--method M] [--threads N]
///  [--out FILE.yaml]`. Returns the exit code (1: no feasible parameter set found); throws
/// UsageError, ConfigError, MotionCsvError for the caller to report.
int run_tune(const std::vector<std::string>& args, const std::string& default_config);

}  // namespace otolith::server
