#include "detector_settings.hpp"

#include "mealassist/common/error.hpp"

namespace mealassist::app {

void apply_settings(const std::vector<std::string>& sets, const std::string& preset,
                    vision::DetectorConfig& c) {
  const std::string where = "--set (preset " + preset + "): ";
  for (const std::string& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      throw UsageError(where + "'" + s +
                       "': give NAME=VALUE (a DetectorConfig field and its value)");
    try {
      vision::set_config_field(c, std::string_view(s).substr(0, eq),
                               std::string_view(s).substr(eq + 1));
    } catch (const ConfigError& e) {
      throw UsageError(where + e.what());
    }
  }
  if (sets.empty()) return;
  try {
    c.validate();
  } catch (const ConfigError& e) {
    throw UsageError(where + e.what());
  }
}

}  // namespace mealassist::app
