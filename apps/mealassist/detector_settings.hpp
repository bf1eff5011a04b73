// `--set NAME=VALUE` on detect and evaluate: any scalar field of vision::DetectorConfig,
// changed on top of the chosen preset (see README "Configuration").
#pragma once

#include <string>
#include <vector>

#include "mealassist/vision/detector.hpp"

namespace mealassist::app {

/// Applies each "NAME=VALUE" to `c` in order (vision::set_config_field), then validates the
/// result. Throws mealassist::UsageError naming the setting that is malformed, unknown, of the
/// wrong type or out of range, and the preset it was applied to.
void apply_settings(const std::vector<std::string>& sets, const std::string& preset,
                    vision::DetectorConfig& c);

}  // namespace mealassist::app
