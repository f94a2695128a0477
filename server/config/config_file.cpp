#include "server/config/config_file.hpp"
#include "controllers/registry/algorithm_registry.hpp"
#include "server/files/atomic_file.hpp"
#include "server/files/directory.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace otolith::server {
namespace fs = std::filesystem;

namespace {

std::string errno_text(int e) {
  return std::strerror(e);
}

// End (one past) of the value text that starts at `pos`: a flow collection up to its closing
// bracket, a quoted scalar up to its closing quote, a plain scalar up to the end of the line or a
// comment (trailing blanks excluded).
std::size_t value_end(const std::string& text, std::size_t pos) {
  if (pos >= text.size()) return pos;
  const char c = text[pos];
  if (c == '[' || c == '{') {
    int depth = 0;
    for (std::size_t i = pos; i < text.size(); ++i) {
      const char d = text[i];
      if (d == '"' || d == '\'') {
        i = value_end(text, i) - 1;
      } else if (d == '[' || d == '{') {
        ++depth;
      } else if (d == ']' || d == '}') {
        if (--depth == 0) return i + 1;
      }
    }
    throw ConfigFileError("an unterminated flow collection");
  }
  if (c == '"') {
    for (std::size_t i = pos + 1; i < text.size(); ++i) {
      if (text[i] == '\\')
        ++i;
      else if (text[i] == '"')
        return i + 1;
    }
    throw ConfigFileError("an unterminated quoted scalar");
  }
  if (c == '\'') {
    for (std::size_t i = pos + 1; i < text.size(); ++i) {
      if (text[i] == '\'' && i + 1 < text.size() && text[i + 1] == '\'')
        ++i;
      else if (text[i] == '\'')
        return i + 1;
    }
    throw ConfigFileError("an unterminated quoted scalar");
  }
  std::size_t end = pos;
  while (end < text.size() && text[end] != '\n' && text[end] != '\r' &&
         !(text[end] == '#' && end > pos && (text[end - 1] == ' ' || text[end - 1] == '\t')))
    ++end;
  while (end > pos && (text[end - 1] == ' ' || text[end - 1] == '\t')) --end;
  return end;
}

std::size_t line_end(const std::string& text, std::size_t pos) {
  const std::size_t eol = text.find('\n', pos);
  return eol == std::string::npos ? text.size() : (eol > 0 && text[eol - 1] == '\r' ? eol - 1 : eol);
}

// Where the text of `node` ends (its last value's end, for a block collection).
std::size_t node_end(const std::string& text, const YAML::Node& node) {
  const auto pos = static_cast<std::size_t>(node.Mark().pos);
  if (node.IsMap() && pos < text.size() && text[pos] != '{') {
    std::size_t end = pos;
    for (const auto& kv : node) end = std::max({end, node_end(text, kv.first), node_end(text, kv.second)});
    return end;
  }
  if (node.IsSequence() && pos < text.size() && text[pos] != '[') {
    std::size_t end = pos;
    for (const auto& e : node) end = std::max(end, node_end(text, e));
    return end;
  }
  if (node.IsNull() || node.Mark().pos < 0) return 0;  // "key:" alone: its key marks the end
  return value_end(text, pos);
}

std::string join(const std::vector<std::string>& path, std::size_t n) {
  std::string out;
  for (std::size_t i = 0; i < n && i < path.size(); ++i) out += (i ? "." : "") + path[i];
  return out;
}

// Lines for path[from..] (nested one level each), the last with the value.
std::string new_lines(const std::vector<std::string>& path, std::size_t from, int indent, const std::string& yaml) {
  std::string out;
  for (std::size_t k = from; k < path.size(); ++k) {
    out += "\n" + std::string(static_cast<std::size_t>(indent + 2 * static_cast<int>(k - from)), ' ') + path[k] + ":";
    if (k + 1 == path.size()) out += " " + yaml;
  }
  return out;
}

// One edit on `text`.
std::string edit_one(const std::string& text, const YamlEdit& edit) {
  const YAML::Node root = YAML::Load(text);
  if (edit.path.empty()) throw ConfigFileError("an empty path");
  if (!root || root.IsNull()) {  // an empty file
    std::string out = text;
    if (!out.empty() && out.back() != '\n') out += '\n';
    return out + new_lines(edit.path, 0, 0, edit.yaml).substr(1) + "\n";
  }
  YAML::Node parent, parent_key;  // the mapping walked down, and its key (none for the root)
  parent.reset(root);
  bool has_parent_key = false;
  for (std::size_t i = 0; i < edit.path.size(); ++i) {
    const std::string field = join(edit.path, i + 1);
    if (!parent.IsMap() && !parent.IsNull())
      throw ConfigFileError(join(edit.path, i) + " is not a mapping in the file");
    const auto ppos = static_cast<std::size_t>(std::max(0, parent.Mark().pos));
    if (parent.IsMap() && ppos < text.size() && text[ppos] == '{')
      throw ConfigFileError(join(edit.path, i) + " is a flow mapping {…} in the file: it is not edited in place");
    YAML::Node key, value;  // reset(), not =: a yaml-cpp Node's = writes into the tree
    bool found = false;
    if (parent.IsMap()) {
      for (const auto& kv : parent)
        if (kv.first.IsScalar() && kv.first.Scalar() == edit.path[i]) {
          key.reset(kv.first);
          value.reset(kv.second);
          found = true;
        }
    }
    if (!found) {
      // Absent: new lines after the parent's last entry (or after its key when it is empty).
      std::string out = text;
      if (parent.IsMap() && parent.size() > 0) {
        int indent = -1;
        for (const auto& kv : parent) {
          indent = kv.first.Mark().column;
          break;
        }
        const std::size_t at = line_end(text, node_end(text, parent));
        out.insert(at, new_lines(edit.path, i, indent, edit.yaml));
        if (at == text.size() && !out.empty() && out.back() != '\n') out += '\n';
      } else if (has_parent_key) {
        const std::size_t at = line_end(text, static_cast<std::size_t>(parent_key.Mark().pos));
        out.insert(at, new_lines(edit.path, i, parent_key.Mark().column + 2, edit.yaml));
      } else {
        throw ConfigFileError(field + ": cannot be added to the file");
      }
      return out;
    }
    if (i + 1 < edit.path.size()) {
      parent.reset(value);
      parent_key.reset(key);
      has_parent_key = true;
      continue;
    }
    // The leaf: replace its value's text.
    std::string out = text;
    if (value.IsSequence() && value.Mark().pos >= 0 && text[static_cast<std::size_t>(value.Mark().pos)] != '[') {
      // A block list: each element in place when the lengths agree.
      const YAML::Node wanted = YAML::Load(edit.yaml);
      if (!wanted.IsSequence() || wanted.size() != value.size())
        throw ConfigFileError(field + " is a block list of " + std::to_string(value.size()) +
                              " elements in the file and the new value has another length: edit it by hand");
      std::vector<std::pair<std::size_t, std::size_t>> spans;
      for (const auto& e : value) {
        if (!e.IsScalar()) throw ConfigFileError(field + ": a nested list in the file");
        const auto p = static_cast<std::size_t>(e.Mark().pos);
        spans.emplace_back(p, value_end(text, p));
      }
      for (std::size_t k = spans.size(); k-- > 0;) {
        std::ostringstream element;
        element << YAML::Dump(wanted[k]);
        out.replace(spans[k].first, spans[k].second - spans[k].first, element.str());
      }
      return out;
    }
    if (value.IsMap()) throw ConfigFileError(field + " is a mapping in the file, not a value");
    std::size_t start, end;
    const auto vpos = value.Mark().pos;
    const bool empty_value =
        value.IsNull() &&
        (vpos < 0 || static_cast<std::size_t>(vpos) >= text.size() ||
         (text[static_cast<std::size_t>(vpos)] != '~' && text.compare(static_cast<std::size_t>(vpos), 4, "null") != 0));
    if (empty_value) {  // "key:" and nothing: after the colon
      const auto kpos = static_cast<std::size_t>(key.Mark().pos);
      const std::size_t colon = text.find(':', kpos + key.Scalar().size());
      if (colon == std::string::npos) throw ConfigFileError(field + ": no ':' after the key");
      start = colon + 1;
      end = value_end(text, start);
      out.replace(start, end - start, " " + edit.yaml);
      return out;
    }
    start = static_cast<std::size_t>(vpos);
    end = value_end(text, start);
    out.replace(start, end - start, edit.yaml);
    return out;
  }
  return text;
}

bool plain_safe(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) return false;
  static const char* const kWords[] = {"true", "false", "yes", "no", "on", "off", "null", "~", "y", "n"};
  std::string lower = s;
  for (auto& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* w : kWords)
    if (lower == w) return false;
  return !(std::isdigit(static_cast<unsigned char>(s[0])) || s[0] == '-' || s[0] == '.');
}

// The start's rules (load_config): a regular file (a FIFO, device or /dev/zero behind a link is
// refused before any read, without blocking) of at most kMaxConfigBytes.
std::string read_file_or_throw(const std::string& path) {
  std::string text;
  if (const std::string why = files::read_regular_file(path, kMaxConfigBytes, text); !why.empty()) {
    const std::string it = why == "no such file"         ? "there is no such file"
                           : why.rfind("larger", 0) == 0 ? "it is " + why
                                                         : "it " + why;
    throw ConfigFileError("cannot use " + path + ": " + it + " (the start would refuse it too): nothing changed");
  }
  return text;
}

// tmp in the same directory, fsync, rename, fsync of the directory; the file either stays as it
// was or has `text`. Throws ConfigFileError.
void write_atomically(const std::string& path, const std::string& text, mode_t mode) {
  const std::string error = files::write_atomically(path, text, mode, ".tmp-save");
  if (!error.empty()) throw ConfigFileError("cannot write " + path + ": " + error);
}

std::string utc_stamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y%m%d-%H%M%S", &tm);
  return buffer;
}

std::string target_of(const std::string& path) {
  if (path.empty())
    throw ConfigFileError("the server was started without a configuration file: there is none to write");
  std::error_code ec;
  const fs::path target = fs::canonical(path, ec);
  if (ec) throw ConfigFileError("cannot read " + path + ": " + ec.message());
  struct stat st {};
  if (::stat(target.c_str(), &st) != 0)
    throw ConfigFileError("cannot read " + target.string() + ": " + errno_text(errno));
  if (!S_ISREG(st.st_mode))
    throw ConfigFileError(
        "the configuration file " + target.string() +
        " is not a regular file (a FIFO, socket or device; the start would refuse it too): nothing changed");
  return target.string();
}

void check_writable(const std::string& target) {
  const std::string dir = fs::path(target).parent_path().string();
  if (::access(target.c_str(), W_OK) != 0)
    throw ConfigFileError("the configuration file " + target + " is not writable (" + errno_text(errno) +
                          "): nothing changed. A systemd install may keep it read-only on purpose; make it writable "
                          "for the server's user, or export the YAML and edit it by hand");
  if (::access(dir.c_str(), W_OK) != 0)
    throw ConfigFileError("the configuration file's directory " + dir + " is not writable (" + errno_text(errno) +
                          "): the backup and the atomic replacement need it; nothing changed. A systemd install may "
                          "keep it read-only (ReadWritePaths=); or export the YAML and edit the file by hand");
}

void prune_backups(const std::string& target, std::size_t keep) {
  const auto backups = config_backups(target);
  for (std::size_t i = keep; i < backups.size(); ++i) ::unlink(backups[i].path.c_str());
}

}  // namespace

std::string shortest_decimal(double value) {
  char b[40];
  int digits = 1;
  for (; digits < 17; ++digits) {
    std::snprintf(b, sizeof b, "%.*g", digits, value);
    if (std::strtod(b, nullptr) == value) break;
  }
  // Whole numbers up to 10^15 without an exponent: 50, not 5e+01.
  const double magnitude = std::fabs(value);
  if (magnitude >= 1.0 && magnitude < 1e15)
    digits = std::max(digits, static_cast<int>(std::floor(std::log10(magnitude))) + 1);
  std::snprintf(b, sizeof b, "%.*g", digits, value);
  return b;
}

// The current file kept as a backup, then `text` written atomically (no validation: the callers').
std::string write_with_backup(const std::string& target, const std::string& text, std::size_t keep);

std::string edit_yaml_values(const std::string& text, const std::vector<YamlEdit>& edits) {
  std::string out = text;
  for (const auto& e : edits) out = edit_one(out, e);  // parsed again after each: marks stay true
  return out;
}

std::string yaml_value_text(const ParameterSpec& spec, const ParameterValue& value) {
  switch (spec.type) {
    case ParameterType::kChoice: {
      if (plain_safe(value.choice)) return value.choice;
      std::string out = "\"";
      for (char c : value.choice) {
        if (c == '"' || c == '\\') out += '\\';
        out += c;
      }
      return out + "\"";
    }
    case ParameterType::kBoolean:
      return value.numbers.at(0) != 0.0 ? "true" : "false";
    case ParameterType::kVector: {
      // By element names where a list could be read in the old order (ParameterSpec::old_order).
      const bool named = !spec.old_order.empty() && spec.elements.size() == value.numbers.size();
      std::string out = named ? "{" : "[";
      for (std::size_t i = 0; i < value.numbers.size(); ++i)
        out += (i ? ", " : "") + (named ? spec.elements[i] + ": " : "") + shortest_decimal(value.numbers[i]);
      return out + (named ? "}" : "]");
    }
    default:
      return shortest_decimal(value.numbers.at(0));
  }
}

std::vector<YamlEdit> parameter_edits(const std::string& text, const std::string& source_name,
                                      const std::string& base_dir, const ServerConfig& running,
                                      std::vector<std::string>& changed) {
  const ServerConfig in_file = load_config_from_string(text, source_name, base_dir);
  std::vector<YamlEdit> edits;
  for (const auto& [name, values] : running.algorithm_parameters) {
    const auto algorithm = cueing::make_algorithm(name);
    const auto file_it = in_file.algorithm_parameters.find(name);
    if (!algorithm || file_it == in_file.algorithm_parameters.end()) continue;
    for (const auto& spec : algorithm->parameter_specs()) {
      const auto& now = values.all().at(spec.name);
      const auto& saved = file_it->second.all().at(spec.name);
      if (now.numbers == saved.numbers && now.choice == saved.choice) continue;
      edits.push_back({{"algorithms", name, spec.name}, yaml_value_text(spec, now)});
      changed.push_back("algorithms." + name + "." + spec.name);
    }
  }
  return edits;
}

ConfigSaveResult save_parameters_to_file(const std::string& path, const ServerConfig& running, std::size_t keep) {
  ConfigSaveResult result;
  result.file = target_of(path);
  const std::string text = read_file_or_throw(result.file);
  const std::string dir = fs::path(result.file).parent_path().string();
  const auto edits = parameter_edits(text, result.file, dir, running, result.changed);
  if (edits.empty()) return result;
  std::string edited;
  try {
    edited = edit_yaml_values(text, edits);
  } catch (const YAML::Exception& e) {
    throw ConfigError(result.file, e.mark.line + 1, e.mark.column + 1, "", e.msg);
  }
  // The loader's verdict on the result, and that it gives exactly the running values.
  const ServerConfig check = load_config_from_string(edited, result.file, dir);
  for (const auto& name : result.changed) {
    const auto first = name.find('.') + 1, second = name.find('.', first);
    const std::string algorithm = name.substr(first, second - first), param = name.substr(second + 1);
    const auto& want = running.algorithm_parameters.at(algorithm).all().at(param);
    const auto& got = check.algorithm_parameters.at(algorithm).all().at(param);
    if (want.numbers != got.numbers || want.choice != got.choice)
      throw ConfigError(result.file, 0, 0, name, "the edited file would not give the running value (nothing written)");
  }
  result.backup = write_with_backup(result.file, edited, keep);  // validated just above
  return result;
}

std::string replace_config_file(const std::string& path, const std::string& text, std::size_t keep) {
  const std::string target = target_of(path);
  (void)load_config_from_string(text, target, fs::path(target).parent_path().string());  // throws: nothing written
  return write_with_backup(target, text, keep);
}

std::string write_with_backup(const std::string& target, const std::string& text, std::size_t keep) {
  if (text.size() > kMaxConfigBytes)
    throw ConfigFileError("the new text is larger than " + files::size_text(kMaxConfigBytes) +
                          " (the start would refuse it): nothing changed");
  check_writable(target);
  struct stat st {};
  if (::stat(target.c_str(), &st) != 0) throw ConfigFileError("cannot read " + target + ": " + errno_text(errno));
  const mode_t mode = st.st_mode & 07777;
  const std::string old_text = read_file_or_throw(target);
  // Several saves within a second: "-2", "-3", … after the highest number kept for that second
  // (never a pruned, lower one again, so the names keep their order).
  const std::string stamp = utc_stamp();
  int highest = 0;
  for (const auto& b : config_backups(target)) {
    const std::string rest = b.name.substr(fs::path(target).filename().string().size() + 5);
    if (rest.compare(0, stamp.size(), stamp) == 0)
      highest = std::max(highest, rest.size() > stamp.size() + 1 ? std::atoi(rest.c_str() + stamp.size() + 1) : 1);
  }
  const std::string backup = target + ".bak-" + stamp + (highest == 0 ? "" : "-" + std::to_string(highest + 1));
  write_atomically(backup, old_text, mode);
  try {
    write_atomically(target, text, mode);
  } catch (const ConfigFileError&) {
    ::unlink(backup.c_str());
    throw;
  }
  prune_backups(target, keep);
  return backup;
}

std::vector<ConfigBackup> config_backups(const std::string& path) {
  std::vector<ConfigBackup> out;
  std::error_code ec;
  const fs::path target = fs::canonical(path, ec);
  if (ec) return out;
  const std::string prefix = target.filename().string() + ".bak-";
  for (const auto& entry : fs::directory_iterator(target.parent_path(), ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0 || !entry.is_regular_file(ec)) continue;
    if (name.size() >= 4 && name.compare(name.size() - 4, 4, ".tmp") == 0) continue;
    if (name.find(".tmp-save") != std::string::npos) continue;
    ConfigBackup b;
    b.name = name;
    b.path = entry.path().string();
    const std::string s = name.substr(prefix.size());
    if (s.size() >= 15 && s[8] == '-')
      b.time_utc = s.substr(0, 4) + "-" + s.substr(4, 2) + "-" + s.substr(6, 2) + "T" + s.substr(9, 2) + ":" +
                   s.substr(11, 2) + ":" + s.substr(13, 2) + "Z";
    b.bytes = static_cast<std::uint64_t>(entry.file_size(ec));
    out.push_back(std::move(b));
  }
  // Newest first: the stamp, then the "-N" of saves within one second, numerically.
  auto key = [&](const ConfigBackup& b) {
    const std::string s = b.name.substr(prefix.size());
    const int n = s.size() > 16 ? std::atoi(s.c_str() + 16) : 1;
    return std::make_pair(s.substr(0, 15), n);
  };
  std::sort(out.begin(), out.end(), [&](const ConfigBackup& a, const ConfigBackup& b) { return key(a) > key(b); });
  return out;
}

std::string restore_config_backup(const std::string& path, const std::string& name, std::size_t keep) {
  (void)target_of(path);  // the file restored over must be one the start reads: a regular file
  const auto backups = config_backups(path);
  if (backups.empty()) throw ConfigFileError("there is no backup of " + path + " to restore");
  const ConfigBackup* chosen = name.empty() ? &backups.front() : nullptr;
  for (const auto& b : backups)
    if (b.name == name) chosen = &b;
  if (chosen == nullptr) throw ConfigFileError("no backup named '" + name + "' next to " + path);
  return replace_config_file(path, read_file_or_throw(chosen->path), keep);
}

}  // namespace otolith::server
