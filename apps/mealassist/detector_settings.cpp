#include "detector_settings.hpp"

#include "mealassist/common/error.hpp"

namespace mealassist::app {

void apply_settings(const std::vector<std::string>& sets, const std::string& preset,
                    vision::DetectorConfig& c, bool refuse_unused) {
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
  // The align_* fields steer the learned alignment (the default preset's); a preset that does
  // not run it would take them and change nothing, so they are refused (after the range
  // checks, which name a bad value first).
  if (refuse_unused && !c.learned_alignment)
    for (const std::string& s : sets)
      if (s.rfind("align_", 0) == 0)
        throw UsageError(where + "'" + s.substr(0, s.find('=')) +
                         "' is a field of the learned face alignment, which preset " + preset +
                         " does not run, so it would change nothing; use --preset default, or "
                         "add --set learned_alignment=true");
}

}  // namespace mealassist::app
