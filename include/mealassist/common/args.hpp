// A small command-line parser shared by the mealassist subcommands.
// Flags are "--name value", "--name=value" or boolean "--name"; everything else is positional.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace mealassist {

class Args {
 public:
  /// value_flags: flags that take a value; bool_flags: flags that take none. Anything else
  /// starting with "--" is a UsageError naming it. "-o" style short aliases map via `aliases`.
  /// A value flag given twice is a UsageError (no silent "last one wins") unless it is listed
  /// in `repeatable` (read those with get_all).
  Args(const std::vector<std::string>& argv, std::set<std::string> value_flags,
       std::set<std::string> bool_flags, std::map<std::string, std::string> aliases = {},
       std::set<std::string> repeatable = {});

  bool has(const std::string& flag) const;
  std::optional<std::string> get(const std::string& flag) const;
  std::string get_or(const std::string& flag, const std::string& fallback) const;
  /// All values given for a repeatable flag, in order.
  std::vector<std::string> get_all(const std::string& flag) const;
  /// Parses a number; a UsageError names the flag when the text is not a finite number.
  double get_double(const std::string& flag, double fallback) const;
  int get_int(const std::string& flag, int fallback) const;
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  std::multimap<std::string, std::string> values_;
  std::set<std::string> bools_;
  std::vector<std::string> positional_;
};

}  // namespace mealassist
