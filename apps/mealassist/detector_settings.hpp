// `--set NAME=VALUE` on detect and evaluate: any scalar field of vision::DetectorConfig,
// changed on top of the chosen preset (see README "Configuration").
#pragma once

#include <string>
#include <vector>

#include "mealassist/vision/detector.hpp"

namespace mealassist::app {

/// Applies each "NAME=VALUE" to `c` in order (vision::set_config_field), then validates the
/// result. Throws mealassist::UsageError naming the setting that is malformed, unknown, of the
/// wrong type or out of range, and the preset it was applied to; and a field of the learned
/// alignment (align_*) when the result does not run it (preset thesis): it would change nothing
/// (unless refuse_unused is false: `evaluate --preset both` gives the settings to both presets).
void apply_settings(const std::vector<std::string>& sets, const std::string& preset,
                    vision::DetectorConfig& c, bool refuse_unused = true);

}  // namespace mealassist::app
