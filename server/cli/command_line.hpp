// Minimal strict option parsing for the `otolith` subcommands (docs/reference/cli.md): every
// command has --help; unknown options or missing values give one clear line on stderr and exit code
// 2.
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace otolith::server {

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct OptionSpec {
  std::string name;  ///< "--config"
  bool takes_value;
  std::string help;
};

struct ParsedOptions {
  std::map<std::string, std::string> values;  ///< name → value ("" for flags)
  bool has(const std::string& name) const { return values.count(name) != 0; }
  std::string get(const std::string& name, const std::string& fallback = "") const {
    const auto it = values.find(name);
    return it == values.end() ? fallback : it->second;
  }
};

/// Throws UsageError("otolith CMD: ...").
ParsedOptions parse_options(const std::string& command, const std::vector<std::string>& args,
                            const std::vector<OptionSpec>& specs);
std::string usage_text(const std::string& synopsis, const std::vector<OptionSpec>& specs);
/// Parses a number option; throws UsageError naming it.
double number_option(const std::string& command, const ParsedOptions& options, const std::string& name, double fallback,
                     double min, double max);

}  // namespace otolith::server
