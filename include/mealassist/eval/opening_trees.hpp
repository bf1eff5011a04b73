// Training the opening trees (vision/align.hpp AlignModel::opening_trees): gradient boosting
// of squared error with regression trees on pixel differences, one number per leaf. Pure: the
// caller reads the pixels (vision::opening_tree_pixels) and draws the random numbers.
#pragma once

#include <random>
#include <span>
#include <vector>

#include "mealassist/vision/align.hpp"

namespace mealassist::eval {

struct OpeningTreeOptions {
  int trees = 200;         ///< boosting rounds, one tree each (0: no opening trees)
  int depth = 4;           ///< splits per tree 2^depth - 1
  int pool = 400;          ///< feature pixels
  double radius = 0.3;     ///< a feature pixel lies within this x the mouth width of its anchor
  double nu = 0.1;         ///< shrinkage: a leaf adds nu x its samples' mean residual
  int splits = 40;         ///< random pixel pairs tried per node (each at its best threshold)
  int min_leaf = 10;       ///< samples a split must leave on either side
  double subsample = 1.0;  ///< the share of the rows each tree is fitted on (1: all)
  /// AlignModel::opening_tree_raise: the most the trees may raise an opening (0: only lower).
  double raise = 0.0;
};

/// Throws mealassist::ConfigError naming the option out of range.
void check(const OpeningTreeOptions& opt);

/// The feature pixels of an opening-tree level: `pool` anchors drawn evenly from the
/// kOpeningAnchors and offsets uniform in the disc of `radius`; no trees yet.
vision::ErtLevel opening_tree_pool(const OpeningTreeOptions& opt, std::mt19937& rng);

/// Fits lv's trees (its feature pixels set by opening_tree_pool) to `target`: `pixels` holds
/// one row of lv.pool() grey values (vision::opening_tree_pixels) per sample, row-major. Each
/// tree fits the residual left by the trees before it (target - their sum). Returns each
/// row's sum of the trees' leaves as the model will add it (after the leaves' int16 rounding).
std::vector<double> fit_opening_trees(const OpeningTreeOptions& opt, std::span<const float> pixels,
                                      std::span<const double> target, std::mt19937& rng,
                                      vision::ErtLevel& lv);

}  // namespace mealassist::eval
