#include "server/cli/command_line.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>

namespace otolith::server {

ParsedOptions parse_options(const std::string& command, const std::vector<std::string>& args,
                            const std::vector<OptionSpec>& specs) {
  ParsedOptions out;
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string name = args[i], value;
    bool inline_value = false;
    if (const auto eq = name.find('='); name.rfind("--", 0) == 0 && eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      inline_value = true;
    }
    const OptionSpec* spec = nullptr;
    for (const auto& s : specs)
      if (s.name == name) spec = &s;
    if (spec == nullptr)
      throw UsageError("otolith " + command + ": unknown argument '" + args[i] + "' (see otolith " + command +
                       " --help)");
    if (spec->takes_value && !inline_value) {
      if (i + 1 >= args.size()) throw UsageError("otolith " + command + ": " + name + " needs a value");
      value = args[++i];
    } else if (!spec->takes_value && inline_value) {
      throw UsageError("otolith " + command + ": " + name + " takes no value");
    }
    if (out.has(name)) throw UsageError("otolith " + command + ": " + name + " given twice");
    out.values[name] = value;
  }
  return out;
}

std::string usage_text(const std::string& synopsis, const std::vector<OptionSpec>& specs) {
  std::ostringstream s;
  s << "usage: " << synopsis << "\n\noptions:\n";
  for (const auto& o : specs) {
    std::string left = "  " + o.name + (o.takes_value ? " VALUE" : "");
    if (left.size() < 26) left.resize(26, ' ');
    s << left << ' ' << o.help << '\n';
  }
  return s.str();
}

double number_option(const std::string& command, const ParsedOptions& options, const std::string& name, double fallback,
                     double min, double max) {
  if (!options.has(name)) return fallback;
  const std::string text = options.get(name);
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || v < min || v > max) {
    std::ostringstream s;
    s << "otolith " << command << ": " << name << " must be a number in [" << min << ", " << max << "] (got '" << text
      << "')";
    throw UsageError(s.str());
  }
  return v;
}

}  // namespace otolith::server
