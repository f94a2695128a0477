// Saving the running algorithm parameters back to the configuration file, on the operator's request
// (POST /api/config/save), and restoring it from a backup
// (docs/guide/dashboard.md#saving-the-configuration).
//
// The file is edited, not re-emitted: engineers keep documented YAML (config/otolith.yaml is more
// comment than value), and yaml-cpp's emitter drops every comment. So each changed parameter's value
// is located by its node's mark (line, column) in the file as it is on disk now and only that
// value's text is replaced (a flow list `[…]`, a plain or quoted scalar, or each element of a block
// list of the same length); a parameter the file does not name is inserted as one line under its
// algorithm's mapping (which is created under `algorithms:` when absent). Everything else — comments,
// blank lines, key order, other sections, edits made by hand since start-up — stays byte for byte.
//
// Before anything is written the edited text is loaded by the same loader as at start-up
// (load_config_from_string) and must give exactly the running values; then the previous file is
// kept as FILE.bak-YYYYmmdd-HHMMSS (UTC; the newest kConfigBackupsKept are kept) and the new text
// replaces the file atomically (temporary file in the same directory, fsync, rename, fsync of the
// directory), with the old file's permission bits. A symbolic link is followed (its target is
// written). Any failure leaves the file as it was.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "server/config/server_config.hpp"

namespace otolith::server {

constexpr std::size_t kConfigBackupsKept = 10;

/// The file cannot be written (read-only directory or file, no file at all): nothing changed.
class ConfigFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One value to write: `path` its keys from the top ({"algorithms", "mpc", "q_weights"}), `yaml` the
/// value's YAML text ("[1, 2, 3]", "0.5", "custom").
struct YamlEdit {
  std::vector<std::string> path;
  std::string yaml;
};

/// `text` with each edit applied in place (see above). Throws ConfigFileError when a value cannot be
/// edited in place (a flow mapping, an alias, a block list of another length) or YAML::Exception
/// when `text` does not parse.
std::string edit_yaml_values(const std::string& text, const std::vector<YamlEdit>& edits);

/// The shortest decimal text that reads back as exactly `value` ("0.4", not 0.40000000000000002;
/// whole numbers up to 10^15 without an exponent: "50", not "5e+01").
std::string shortest_decimal(double value);

/// A parameter value as YAML: numbers in their shortest form that reads back exactly, vectors as a
/// flow list (a flow mapping by element names where ParameterSpec::old_order is set), booleans
/// true/false, a choice plain when safe, else double-quoted.
std::string yaml_value_text(const ParameterSpec& spec, const ParameterValue& value);

/// The edits that make the file's `text` give `running`'s algorithm parameters (the dotted names in
/// `changed`). Throws ConfigError when `text` itself does not load.
std::vector<YamlEdit> parameter_edits(const std::string& text, const std::string& source_name,
                                      const std::string& base_dir, const ServerConfig& running,
                                      std::vector<std::string>& changed);

struct ConfigSaveResult {
  std::string file;                  ///< the path written (a symbolic link's target)
  std::string backup;                ///< the previous file kept as; "" when nothing was written
  std::vector<std::string> changed;  ///< "algorithms.NAME.PARAM" of each value written
};

/// Writes `running`'s algorithm parameters into the file at `path` (see above). Nothing to change:
/// nothing written, `changed` empty. Throws ConfigError (the result would not load, or would not give
/// the running values: nothing written) or ConfigFileError (cannot read or write: nothing written).
ConfigSaveResult save_parameters_to_file(const std::string& path, const ServerConfig& running,
                                         std::size_t keep_backups = kConfigBackupsKept);

/// Validates `text` with the loader, keeps the current file as a backup and replaces it atomically.
/// Returns the backup's path. Throws ConfigError / ConfigFileError; nothing changes then.
std::string replace_config_file(const std::string& path, const std::string& text,
                                std::size_t keep_backups = kConfigBackupsKept);

struct ConfigBackup {
  std::string name;  ///< file name (in the configuration file's directory)
  std::string path;
  std::string time_utc;  ///< from the name, ISO 8601
  std::uint64_t bytes = 0;
};
/// The backups of the file at `path`, newest first.
std::vector<ConfigBackup> config_backups(const std::string& path);

/// Restores the backup `name` (one of config_backups(path); "" = the newest): validated by the loader,
/// then written like a save (so the file it replaces is kept as a backup too). Returns that backup's
/// path. Throws ConfigError (the backup does not load), ConfigFileError (no such backup, cannot write).
std::string restore_config_backup(const std::string& path, const std::string& name,
                                  std::size_t keep_backups = kConfigBackupsKept);

}  // namespace otolith::server
