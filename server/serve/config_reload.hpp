// SIGHUP: re-read the configuration file and apply what can change at run time (the algorithm
// parameters and the active algorithm), like PUT /api/config: validated as a whole first, then only
// what changed is applied (an unchanged file switches nothing), and the fields that changed in the
// file but need a restart are named, never silently ignored.
#pragma once

#include <string>
#include <vector>

namespace otolith::server {

class CueingServer;

/// Dotted paths of the leaves that differ between two YAML documents (a key present in one only
/// counts as a difference), skipping the top-level keys in `skip`. Throws YAML exceptions on text
/// that does not parse.
std::vector<std::string> yaml_differences(const std::string& before, const std::string& after,
                                          const std::vector<std::string>& skip = {});

class ConfigReloader {
 public:
  /// `applied_text`: the text of the file the running configuration was loaded from.
  ConfigReloader(CueingServer& server, std::string applied_text);

  struct Result {
    enum class Outcome { kApplied, kRejected, kBusy } outcome = Outcome::kApplied;
    std::string error;                      ///< kRejected: why (nothing changed)
    std::vector<std::string> applied;       ///< e.g. "algorithm", "algorithms.classical"
    std::vector<std::string> restart_only;  ///< changed in the file, not applied (need a restart)
    std::string describe() const;           ///< one log line
  };
  /// Runs on the HTTP thread. kBusy: an algorithm switch is in progress; nothing changed, try again.
  Result reload();

 private:
  CueingServer& server_;
  std::string applied_text_;
};

/// The whole text of a file ("" if it cannot be read).
std::string read_text_file(const std::string& path);

}  // namespace otolith::server
