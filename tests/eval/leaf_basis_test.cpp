// eval::compress_leaves: leaves that lie in a few directions keep their offsets in that many
// components; fewer leave out a measured share; levels with a basis, or asked for none, stay.
#include "mealassist/eval/leaf_basis.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace {

using namespace mealassist;

// A level of `trees` trees of depth 2 whose leaves (of `len` offsets) are random mixes of
// `rank` fixed random directions.
vision::ErtLevel level_of_rank(std::size_t len, int rank, int trees, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, 1.0f);
  std::vector<std::vector<float>> dirs(static_cast<std::size_t>(rank), std::vector<float>(len));
  for (auto& d : dirs)
    for (float& v : d) v = 0.01f * g(rng);
  vision::ErtLevel lv;
  lv.depth = 2;
  lv.anchor = {0, 1};
  lv.delta = {{0.0, 0.0}, {0.1, 0.0}};
  lv.splits.assign(static_cast<std::size_t>(trees) * 3, vision::ErtSplit{0, 1, 0.0f});
  std::vector<float> leaves(static_cast<std::size_t>(trees) * 4 * len, 0.0f);
  for (std::size_t i = 0; i < leaves.size() / len; ++i)
    for (const auto& d : dirs) {
      const float w = g(rng);
      for (std::size_t j = 0; j < len; ++j) leaves[i * len + j] += w * d[j];
    }
  lv.set_leaves(leaves);
  return lv;
}

// The offsets a level's leaf i stands for.
std::vector<float> offsets_of(const vision::ErtLevel& lv, std::size_t i, std::size_t len) {
  std::vector<float> out(len, 0.0f);
  if (lv.components == 0) {
    for (std::size_t j = 0; j < len; ++j) out[j] = lv.leaf(i * len + j);
    return out;
  }
  const auto k = static_cast<std::size_t>(lv.components);
  for (std::size_t c = 0; c < k; ++c)
    for (std::size_t j = 0; j < len; ++j) out[j] += lv.leaf(i * k + c) * lv.basis[c * len + j];
  return out;
}

TEST(CompressLeaves, LeavesOfRankKKeepTheirOffsetsInKComponents) {
  const std::size_t len = 40;
  const vision::ErtLevel before = level_of_rank(len, 5, 50, 3);
  vision::ErtLevel lv = before;
  const double lost = eval::compress_leaves(lv, len, 5);
  EXPECT_LT(lost, 1e-3);
  ASSERT_EQ(lv.components, 5);
  ASSERT_EQ(lv.basis.size(), 5 * len);
  ASSERT_EQ(lv.leaves.size(), 50u * 4u * 5u);
  float largest = 0.0f;
  for (std::size_t i = 0; i < 200; ++i) {
    const auto a = offsets_of(before, i, len), b = offsets_of(lv, i, len);
    for (std::size_t j = 0; j < len; ++j) {
      largest = std::max(largest, std::fabs(a[j]));
      EXPECT_NEAR(b[j], a[j], 2e-5) << i << " " << j;
    }
  }
  EXPECT_GT(largest, 0.01f);  // the leaves are not all near zero
  // The basis rows are orthonormal.
  for (std::size_t r = 0; r < 5; ++r)
    for (std::size_t q = 0; q < 5; ++q) {
      double dot = 0;
      for (std::size_t j = 0; j < len; ++j) dot += lv.basis[r * len + j] * lv.basis[q * len + j];
      EXPECT_NEAR(dot, r == q ? 1.0 : 0.0, 1e-5) << r << " " << q;
    }
}

TEST(CompressLeaves, FewerComponentsThanTheRankLeaveOutAShareTheyReport) {
  const std::size_t len = 136;
  vision::ErtLevel lv = level_of_rank(len, 6, 40, 5);
  const vision::ErtLevel before = lv;
  const double lost = eval::compress_leaves(lv, len, 3);
  EXPECT_GT(lost, 0.2);  // three of six equal directions: about half the norm's square
  EXPECT_LT(lost, 0.95);
  double diff = 0, whole = 0;
  for (std::size_t i = 0; i < 160; ++i) {
    const auto a = offsets_of(before, i, len), b = offsets_of(lv, i, len);
    for (std::size_t j = 0; j < len; ++j)
      diff += (a[j] - b[j]) * (a[j] - b[j]), whole += a[j] * a[j];
  }
  EXPECT_NEAR(std::sqrt(diff / whole), lost, 0.01);
}

TEST(CompressLeaves, ALevelWithABasisOrNoComponentsAskedForIsLeftAsItIs) {
  const std::size_t len = 40;
  vision::ErtLevel lv = level_of_rank(len, 4, 10, 7);
  const vision::ErtLevel plain = lv;
  EXPECT_EQ(eval::compress_leaves(lv, len, 0), 0.0);
  EXPECT_EQ(eval::compress_leaves(lv, len, 40), 0.0);  // not fewer than the offsets
  EXPECT_EQ(lv.components, 0);
  EXPECT_EQ(lv.leaves, plain.leaves);
  std::vector<vision::ErtLevel> levels{lv, lv};
  EXPECT_LT(eval::compress_leaves(levels, len, 4), 1e-3);
  const vision::ErtLevel once = levels[0];
  EXPECT_EQ(eval::compress_leaves(levels, len, 2), 0.0);  // already in a basis: kept
  EXPECT_EQ(levels[0].components, 4);
  EXPECT_EQ(levels[0].basis, once.basis);
  EXPECT_EQ(levels[0].leaves, once.leaves);
}

}  // namespace
