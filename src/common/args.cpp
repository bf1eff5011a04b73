#include "mealassist/common/args.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "mealassist/common/error.hpp"

namespace mealassist {

Args::Args(const std::vector<std::string>& argv, std::set<std::string> value_flags,
           std::set<std::string> bool_flags, std::map<std::string, std::string> aliases,
           std::set<std::string> repeatable) {
  for (size_t i = 0; i < argv.size(); ++i) {
    std::string a = argv[i];
    if (auto it = aliases.find(a); it != aliases.end()) a = it->second;
    if (a.size() > 2 && a.rfind("--", 0) == 0) {
      std::string name = a.substr(2);
      std::optional<std::string> inline_value;
      if (auto eq = name.find('='); eq != std::string::npos) {
        inline_value = name.substr(eq + 1);
        name = name.substr(0, eq);
      }
      if (value_flags.count(name)) {
        if (values_.count(name) && !repeatable.count(name))
          throw UsageError("option --" + name + " given more than once");
        if (inline_value) {
          values_.emplace(name, *inline_value);
        } else if (i + 1 < argv.size()) {
          values_.emplace(name, argv[++i]);
        } else {
          throw UsageError("option --" + name + " needs a value");
        }
      } else if (bool_flags.count(name)) {
        if (inline_value) throw UsageError("option --" + name + " takes no value");
        bools_.insert(name);
      } else {
        throw UsageError("unknown option --" + name);
      }
    } else {
      positional_.push_back(a);
    }
  }
}

bool Args::has(const std::string& flag) const { return bools_.count(flag) || values_.count(flag); }

std::optional<std::string> Args::get(const std::string& flag) const {
  auto range = values_.equal_range(flag);
  if (range.first == range.second) return std::nullopt;
  return std::prev(range.second)->second;  // only a repeatable flag has more than one
}

std::string Args::get_or(const std::string& flag, const std::string& fallback) const {
  return get(flag).value_or(fallback);
}

std::vector<std::string> Args::get_all(const std::string& flag) const {
  std::vector<std::string> out;
  auto range = values_.equal_range(flag);
  for (auto it = range.first; it != range.second; ++it) out.push_back(it->second);
  return out;
}

double Args::get_double(const std::string& flag, double fallback) const {
  auto v = get(flag);
  if (!v) return fallback;
  errno = 0;
  char* end = nullptr;
  double d = std::strtod(v->c_str(), &end);
  if (v->empty() || *end != '\0' || errno == ERANGE || !std::isfinite(d))
    throw UsageError("option --" + flag + " needs a number, got '" + *v + "'");
  return d;
}

int Args::get_int(const std::string& flag, int fallback) const {
  auto v = get(flag);
  if (!v) return fallback;
  errno = 0;
  char* end = nullptr;
  long n = std::strtol(v->c_str(), &end, 0);
  if (v->empty() || *end != '\0' || errno == ERANGE || n < -2147483647L || n > 2147483647L)
    throw UsageError("option --" + flag + " needs a whole number, got '" + *v + "'");
  return static_cast<int>(n);
}

}  // namespace mealassist
