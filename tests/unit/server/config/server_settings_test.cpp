// The server's typed settings are declared once (server/config/server_settings.hpp): the reader
// enforces every declared bound, naming the line and field; the defaults are the ServerConfig's;
// docs/reference/configuration.md and docs/reference/kinematics.md list every setting with the declared
// default and bounds.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include <algorithm>

#include "server/config/server_config.hpp"
#include "server/config/server_settings.hpp"
#include "server/files/directory.hpp"

using otolith::ParameterType;
using otolith::server::ConfigError;
using otolith::server::load_config_from_string;
using otolith::server::server_settings;
using otolith::server::ServerConfig;
using otolith::server::ServerSetting;

namespace {
constexpr double kPi = 3.14159265358979323846;

// "a.b.c" with value V as nested YAML; the value is on line (number of segments).
std::string yaml_at(const std::string& path, const std::string& value) {
  std::string out, indent;
  std::stringstream segments(path);
  std::string segment;
  std::vector<std::string> parts;
  while (std::getline(segments, segment, '.')) parts.push_back(segment);
  for (std::size_t i = 0; i < parts.size(); ++i) {
    out += indent + parts[i] + ":" + (i + 1 == parts.size() ? " " + value : "") + "\n";
    indent += "  ";
  }
  return out;
}

int depth(const std::string& path) {
  return 1 + static_cast<int>(std::count(path.begin(), path.end(), '.'));
}

std::string text(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// The error loading `yaml`, or "" if it loads.
std::string refusal(const std::string& yaml, int* line = nullptr, std::string* field = nullptr) {
  try {
    load_config_from_string(yaml, "test.yaml", ".");
  } catch (const ConfigError& e) {
    if (line != nullptr) *line = e.line();
    if (field != nullptr) *field = e.field();
    return e.what();
  }
  return "";
}

// A YAML mapping tree written as text (keys sorted; the reader does not care for the order).
struct Tree {
  std::map<std::string, Tree> children;
  std::string value;
  std::string yaml(const std::string& indent) const {
    std::string out;
    for (const auto& [key, child] : children)
      out +=
          indent + key + ":" + (child.children.empty() ? " " + child.value + "\n" : "\n" + child.yaml(indent + "  "));
    return out;
  }
  std::size_t size() const {
    std::size_t n = children.size();
    for (const auto& kv : children) n += kv.second.size();
    return n;
  }
};

std::string read_file(const std::string& path) {
  std::string text;
  const std::string why = otolith::server::files::read_regular_file(path, 1u << 20, text);
  EXPECT_EQ(why, "") << path;
  return text;
}
}  // namespace

TEST(ServerSettings, EveryDeclaredBoundIsEnforcedNamingTheLineAndTheField) {
  // GIVEN every declared setting, a file giving it a value just outside its bounds (or of the wrong
  // kind), the bounds the defaults imply for those that depend on another setting
  const ServerConfig defaults;
  std::size_t checked = 0;
  for (const ServerSetting& s : server_settings()) {
    const auto& spec = s.spec;
    const double max = s.max_given ? s.max_given(defaults) : spec.max;
    std::vector<std::pair<std::string, std::string>> bad;  // value, what the message says
    switch (spec.type) {
      case ParameterType::kNumber:
        bad.push_back({text(max + 1e-3 * std::max(1.0, std::abs(max))), "must be in ["});
        bad.push_back({text(spec.min - 1e-3 * std::max(1.0, std::abs(spec.min))), "must be in ["});
        bad.push_back({"fast", "must be a number"});
        break;
      case ParameterType::kInteger:
        bad.push_back({text(max + 1), "must be in ["});
        bad.push_back({text(spec.min - 1), "must be in ["});
        bad.push_back({text(spec.min + 0.5), "must be an integer"});
        break;
      case ParameterType::kBoolean:
        bad.push_back({"maybe", "must be true or false"});
        break;
      case ParameterType::kVector:
        bad.push_back({"[0, " + text(max * 1.01) + ", 0]", "element 1 must be within"});
        bad.push_back({"[0, 0]", "must be a list of 3 numbers"});
        break;
      case ParameterType::kChoice:
        bad.push_back({"nonsense", "(got nonsense)"});
        break;
    }
    for (const auto& [value, says] : bad) {
      int line = 0;
      std::string field;
      const std::string what = refusal(yaml_at(spec.name, value), &line, &field);
      // THEN it is refused, naming the field and the value's line
      EXPECT_EQ(field, spec.name) << spec.name << ": " << value << " → " << what;
      EXPECT_EQ(line, depth(spec.name)) << what;
      EXPECT_NE(what.find(says), std::string::npos) << what;
      ++checked;
    }
  }
  EXPECT_GT(checked, 150u);
}

TEST(ServerSettings, AValueInTheFilesUnitLandsInTheFieldInSi) {
  // GIVEN values in the units the file writes (ms, degrees) and the fields in SI, by hand
  const auto c = load_config_from_string(
      "loop:\n  input_timeout_ms: 250\n  phase_offset_ms: 0.5\n"
      "engage:\n  neutral_return:\n    rotation_speed_deg_s: 3\n"
      "platform:\n  limits:\n    pitch:\n      max_deg: 20\n  workspace: box\n"
      "vestibular:\n  canals:\n    yaw:\n      threshold_deg_s: 2\n"
      "dds:\n  input: ros2_imu\n  domain: 7\n"
      "vehicle:\n  head_offset_m: [0.1, -0.37, -0.65]\n",
      "test.yaml", ".");
  EXPECT_DOUBLE_EQ(c.loop.input_timeout_s, 0.25);
  EXPECT_DOUBLE_EQ(c.loop.phase_offset_s, 0.5e-3);
  EXPECT_DOUBLE_EQ(c.engine.neutral_return.rotation_speed_rad_s, 3.0 * kPi / 180.0);
  EXPECT_DOUBLE_EQ(c.context.limits.dof[4].position_max, 20.0 * kPi / 180.0);
  EXPECT_EQ(c.context.workspace, otolith::platform::WorkspaceMode::kBox);
  EXPECT_DOUBLE_EQ(c.context.vestibular.canal[2].threshold_rad_s, 2.0 * kPi / 180.0);
  EXPECT_EQ(c.dds.input, otolith::server::InputSource::kRos2Imu);
  EXPECT_EQ(c.dds.domain, 7);
  EXPECT_DOUBLE_EQ(c.engine.vehicle_head_offset_m.y(), -0.37);
  // AND a bound that depends on another setting follows it: at 1 kHz half a period is 0.5 ms
  EXPECT_NE(refusal("loop:\n  rate_hz: 1000\n  phase_offset_ms: 0.6\n").find("loop.phase_offset_ms"),
            std::string::npos);
  EXPECT_EQ(refusal("loop:\n  rate_hz: 1000\n  phase_offset_ms: 0.5\n"), "");
}

TEST(ServerSettings, AFileWritingEveryDeclaredDefaultGivesWhatAnEmptyFileGives) {
  // GIVEN a file that writes every setting at its declared default, in the file's unit
  Tree root;
  for (const ServerSetting& s : server_settings()) {
    const auto& spec = s.spec;
    Tree* node = &root;
    std::stringstream segments(spec.name);
    for (std::string segment; std::getline(segments, segment, '.');) node = &node->children[segment];
    if (spec.type == ParameterType::kChoice)
      node->value = spec.default_choice;
    else if (spec.type == ParameterType::kBoolean)
      node->value = spec.default_value.at(0) != 0.0 ? "true" : "false";
    else if (spec.type == ParameterType::kVector)
      node->value = "[" + text(spec.default_value.at(0)) + ", " + text(spec.default_value.at(1)) + ", " +
                    text(spec.default_value.at(2)) + "]";
    else
      node->value = text(spec.default_value.at(0));
  }
  const std::string yaml = root.yaml("");
  // WHEN it loads (every default is within its bounds) THEN each field is the empty file's
  const ServerConfig written = load_config_from_string(yaml, "test.yaml", ".");
  const ServerConfig empty = load_config_from_string("", "test.yaml", ".");
  for (const ServerSetting& s : server_settings()) {
    const auto a = s.get(written);
    const auto b = s.get(empty);
    EXPECT_EQ(a.choice, b.choice) << s.spec.name;
    ASSERT_EQ(a.numbers.size(), b.numbers.size()) << s.spec.name;
    for (std::size_t i = 0; i < a.numbers.size(); ++i)
      EXPECT_NEAR(a.numbers[i], b.numbers[i], 1e-12 * std::abs(b.numbers[i])) << s.spec.name;
  }
  EXPECT_EQ(static_cast<std::size_t>(std::count(yaml.begin(), yaml.end(), ':')), root.size()) << yaml;
}

namespace {
// The fields a docs table names in its first column: `a.{x,y}.b` / `c` (a sibling of the one
// before) / `d`, `e`, prefixed with `section`.
std::vector<std::string> documented_names(const std::string& cell, const std::string& section) {
  std::vector<std::string> out;
  std::string previous;
  const std::regex code("`([^`]+)`");
  for (std::sregex_iterator it(cell.begin(), cell.end(), code), end; it != end; ++it) {
    std::string name = (*it)[1];
    if (name.find('.') == std::string::npos && !previous.empty() && previous.find('.') != std::string::npos)
      name = previous.substr(0, previous.rfind('.') + 1) + name;
    previous = name;
    std::vector<std::string> expanded{name};
    for (bool more = true; more;) {
      more = false;
      std::vector<std::string> next;
      for (const auto& n : expanded) {
        const auto open = n.find('{');
        if (open == std::string::npos) {
          next.push_back(n);
          continue;
        }
        more = true;
        const auto close = n.find('}', open);
        std::stringstream alternatives(n.substr(open + 1, close - open - 1));
        for (std::string a; std::getline(alternatives, a, ',');)
          next.push_back(n.substr(0, open) + a + n.substr(close + 1));
      }
      expanded = next;
    }
    for (const auto& n : expanded) out.push_back(section.empty() ? n : section + "." + n);
  }
  return out;
}

std::vector<std::string> cells_of(const std::string& row) {
  std::vector<std::string> cells;
  std::string cell;
  for (std::size_t i = 1; i < row.size(); ++i) {
    if (row[i] == '|' && row[i - 1] != '\\') {
      cells.push_back(cell);
      cell.clear();
    } else {
      cell += row[i];
    }
  }
  return cells;
}

// A number as the docs write it, and half a unit of its last digit (it may be rounded there).
struct Written {
  double value = 0.0;
  double resolution = 0.0;
  bool holds(double v) const { return std::abs(v - value) <= resolution + 1e-9 * std::abs(v); }
};

// The numbers a bounds or default cell writes ("−5 … −1e-6", "integer 1 … 1000", "0.3"), with
// the typographic minus; nothing if a side is not a plain number.
std::vector<Written> numbers_in(std::string cell) {
  for (std::size_t at; (at = cell.find("\u2212")) != std::string::npos;) cell.replace(at, 3, "-");
  const std::regex side("^\\s*(integer\\s+)?(-?[0-9.]+(e-?[0-9]+)?)(\\s+[^ …]*)?\\s*$");
  std::vector<Written> out;
  std::stringstream sides(std::regex_replace(cell, std::regex("…"), "|"));
  for (std::string s; std::getline(sides, s, '|');) {
    std::smatch m;
    if (!std::regex_match(s, m, side)) return {};
    const std::string number = m[2];
    const auto point = number.find('.');
    const bool exponent = number.find('e') != std::string::npos;
    const double digits = point == std::string::npos ? 0.0 : static_cast<double>(number.size() - point - 1);
    out.push_back({std::stod(number), exponent ? 0.0 : 0.5 * std::pow(10.0, -digits)});
  }
  return out;
}
}  // namespace

TEST(ServerSettings, TheReferenceListsEverySettingWithItsDeclaredDefaultAndBounds) {
  // GIVEN the reference pages' tables, read by section ("## `loop`"; docs/reference/kinematics.md is
  // platform.kinematics)
  struct Row {
    std::string default_cell, bounds_cell;
    bool alone = false;  // the row names one field only
  };
  std::map<std::string, Row> documented;
  for (const auto& [file, top] :
       {std::pair<std::string, std::string>{"docs/reference/configuration.md", ""},
        std::pair<std::string, std::string>{"docs/reference/kinematics.md", "platform.kinematics"}}) {
    std::stringstream page(read_file(std::string(OTOLITH_SOURCE_DIR) + "/" + file));
    std::string section = top;
    int default_column = -1, bounds_column = -1;
    for (std::string line; std::getline(page, line);) {
      std::smatch m;
      if (top.empty() && std::regex_match(line, m, std::regex("^## `([a-z_]+)`.*"))) section = m[1];
      if (line.rfind("| field", 0) == 0) {
        const auto header = cells_of(line);
        default_column = bounds_column = -1;
        for (std::size_t i = 0; i < header.size(); ++i) {
          if (header[i].find("default") != std::string::npos) default_column = static_cast<int>(i);
          if (header[i].find("bounds") != std::string::npos) bounds_column = static_cast<int>(i);
        }
        continue;
      }
      if (line.rfind("| `", 0) != 0) continue;
      const auto cells = cells_of(line);
      const auto names = documented_names(cells.at(0), section);
      for (const auto& name : names) {
        Row& row = documented[name];
        if (default_column >= 0) row.default_cell = cells.at(static_cast<std::size_t>(default_column));
        if (bounds_column >= 0) row.bounds_cell = cells.at(static_cast<std::size_t>(bounds_column));
        row.alone = names.size() == 1;
      }
    }
  }
  // THEN every declared setting has a row, and where a row names one field and writes plain
  // numbers, they are the declared default and bounds
  std::size_t compared = 0;
  for (const ServerSetting& s : server_settings()) {
    const auto& spec = s.spec;
    const auto it = documented.find(spec.name);
    if (it == documented.end()) {
      ADD_FAILURE() << spec.name << " is not in docs/reference/configuration.md";
      continue;
    }
    if (!it->second.alone) continue;
    const auto bounds = numbers_in(it->second.bounds_cell);
    if (bounds.size() == 2 && (spec.type == ParameterType::kNumber || spec.type == ParameterType::kInteger)) {
      EXPECT_TRUE(bounds[0].holds(spec.min)) << spec.name << ": " << it->second.bounds_cell << " vs " << spec.min;
      EXPECT_TRUE(bounds[1].holds(spec.max)) << spec.name << ": " << it->second.bounds_cell << " vs " << spec.max;
      ++compared;
    }
    const auto value = numbers_in(it->second.default_cell);
    if (value.size() == 1 && spec.type != ParameterType::kVector && spec.type != ParameterType::kChoice) {
      EXPECT_TRUE(value[0].holds(spec.default_value.at(0)))
          << spec.name << ": " << it->second.default_cell << " vs " << spec.default_value.at(0);
      ++compared;
    }
  }
  EXPECT_GT(compared, 30u);
}
