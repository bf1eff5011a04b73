// The leaves of a tree level in a smaller basis (vision::ErtLevel::basis): the principal
// directions of the level's leaf offsets. Pure.
#pragma once

#include <cstddef>
#include <vector>

#include "mealassist/vision/align.hpp"

namespace mealassist::eval {

/// Replaces a level's leaves (offsets of `offsets` numbers each) with their coefficients on
/// the level's `components` leading principal directions (a singular value decomposition of
/// the leaves, not centred: a leaf of zeros stays zeros); returns the share of the leaves'
/// norm left out (the Frobenius norm of the change / that of the leaves). A level that
/// already has a basis, or `components` of 0 or >= offsets, is left as it is (0 returned).
double compress_leaves(vision::ErtLevel& lv, std::size_t offsets, int components);

/// compress_leaves on every level; the largest share left out.
double compress_leaves(std::vector<vision::ErtLevel>& levels, std::size_t offsets, int components);

}  // namespace mealassist::eval
