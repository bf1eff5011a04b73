// Plots of the simulated accuracy experiment, drawn with OpenCV (like the thesis's
// Fig. 2.14 and 2.15), and a CSV of every measured grid point.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "mealassist/stereo/experiment.hpp"

namespace mealassist::io {

using ModelGridResults = std::pair<std::string, std::vector<stereo::GridDistanceResult>>;

/// Writes into dir (created if missing):
///   grid_xy_<model>.png  measured vs true grid points per Z (errors magnified, Fig. 2.14),
///   grid_error_vs_z.png  mean and worst |error| per axis against Z, every model (Fig. 2.15),
///   grid_points.csv      model, Z, truth and measured X Y Z, status.
/// Returns the written paths. Throws IoError naming the file that cannot be written.
std::vector<std::string> write_grid_plots(const std::string& dir,
                                          const std::vector<ModelGridResults>& results);

}  // namespace mealassist::io
