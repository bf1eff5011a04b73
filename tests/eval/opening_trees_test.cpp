// The opening trees' trainer (eval/opening_trees.hpp): gradient boosting on pixel differences,
// on made-up pixels whose answer is known.
#include "mealassist/eval/opening_trees.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "mealassist/common/error.hpp"

namespace {

using namespace mealassist;
using eval::OpeningTreeOptions;

constexpr std::size_t kPool = 16;

// n rows of kPool random grey levels; the target is +0.1 where pixel 3 is darker than pixel 7
// by more than 20, -0.05 elsewhere, plus 0.02 x (pixel 11 - pixel 12) / 255.
struct Rows {
  std::vector<float> pixels;
  std::vector<double> target;
};
Rows made_up(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> grey(0, 255);
  Rows r;
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<float> px(kPool);
    for (float& v : px) v = static_cast<float>(grey(rng));
    r.pixels.insert(r.pixels.end(), px.begin(), px.end());
    r.target.push_back((px[7] - px[3] > 20 ? 0.1 : -0.05) + 0.02 * (px[11] - px[12]) / 255.0);
  }
  return r;
}

double mean_abs(const std::vector<double>& a, const std::vector<double>& b) {
  double e = 0;
  for (std::size_t i = 0; i < a.size(); ++i) e += std::abs(a[i] - b[i]);
  return e / static_cast<double>(a.size());
}

// The target's own spread: the error of predicting nothing.
double mean_abs(const std::vector<double>& a) { return mean_abs(a, std::vector<double>(a.size())); }

vision::ErtLevel pool_of(const OpeningTreeOptions& opt) {
  std::mt19937 rng(3);
  vision::ErtLevel lv = eval::opening_tree_pool(opt, rng);
  return lv;
}

TEST(OpeningTrees, ThePoolHasItsSizeAnchorsAmongTheTwentyThreeAndOffsetsInTheDisc) {
  OpeningTreeOptions opt;
  opt.pool = 500;
  opt.radius = 0.25;
  const vision::ErtLevel lv = pool_of(opt);
  ASSERT_EQ(lv.pool(), 500u);
  EXPECT_EQ(lv.depth, opt.depth);
  std::vector<int> seen(vision::kOpeningAnchors, 0);
  for (std::size_t i = 0; i < lv.pool(); ++i) {
    ASSERT_LT(lv.anchor[i], vision::kOpeningAnchors);
    ++seen[lv.anchor[i]];
    EXPECT_LE(std::hypot(lv.delta[i].x, lv.delta[i].y), 0.25 + 1e-12);
  }
  EXPECT_GT(*std::min_element(seen.begin(), seen.end()), 0);  // every anchor drawn
}

TEST(OpeningTrees, BoostingLearnsAPixelDifferenceRuleThatHoldsOnRowsItNeverSaw) {
  OpeningTreeOptions opt;
  opt.trees = 150;
  opt.depth = 3;
  opt.splits = 30;
  vision::ErtLevel lv;
  lv.depth = opt.depth;
  lv.anchor.assign(kPool, 0);
  lv.delta.assign(kPool, {0.0, 0.0});
  const Rows train = made_up(4000, 1), test = made_up(1000, 2);
  std::mt19937 rng(5);
  const std::vector<double> fit = eval::fit_opening_trees(opt, train.pixels, train.target, rng, lv);
  ASSERT_EQ(fit.size(), train.target.size());
  ASSERT_EQ(lv.trees(), 150u);
  ASSERT_EQ(lv.leaves.size(), 150u * 8u);
  // What the trainer returns is what the model adds.
  for (std::size_t i = 0; i < 50; ++i)
    EXPECT_EQ(fit[i], vision::opening_tree_sum(
                          lv, std::span<const float>(train.pixels).subspan(i * kPool, kPool)));
  EXPECT_LT(mean_abs(fit, train.target), 0.15 * mean_abs(train.target));
  std::vector<double> pred;
  for (std::size_t i = 0; i < test.target.size(); ++i)
    pred.push_back(vision::opening_tree_sum(
        lv, std::span<const float>(test.pixels).subspan(i * kPool, kPool)));
  EXPECT_LT(mean_abs(pred, test.target), 0.2 * mean_abs(test.target));
  // The splits read the two pixels of the rule most.
  int rule = 0;
  for (const vision::ErtSplit& s : lv.splits)
    rule += (s.a == 3 || s.a == 7) && (s.b == 3 || s.b == 7);
  EXPECT_GT(rule, 20);
}

TEST(OpeningTrees, ANodeTooSmallToSplitSendsEveryRowOneWayAndTheLeavesAreMeans) {
  OpeningTreeOptions opt;
  opt.trees = 1;
  opt.depth = 1;
  opt.nu = 1.0;
  opt.subsample = 1.0;
  opt.min_leaf = 10;
  vision::ErtLevel lv;
  lv.depth = 1;
  lv.anchor.assign(kPool, 0);
  lv.delta.assign(kPool, {0.0, 0.0});
  const Rows few = made_up(19, 4);  // fewer than 2 x min_leaf
  std::mt19937 rng(1);
  const std::vector<double> fit = eval::fit_opening_trees(opt, few.pixels, few.target, rng, lv);
  double mean = 0;
  for (double t : few.target) mean += t / 19.0;
  for (double f : fit) EXPECT_NEAR(f, mean, 1e-5);  // one leaf for all: their mean
}

TEST(OpeningTrees, BadOptionsAndMismatchedPixelsAreConfigErrorsNamingThem) {
  const auto refused = [](auto edit) {
    OpeningTreeOptions o;
    edit(o);
    try {
      eval::check(o);
    } catch (const ConfigError& e) {
      return std::string(e.what()).find("--opening-tree") != std::string::npos;
    }
    return false;
  };
  EXPECT_TRUE(refused([](OpeningTreeOptions& o) { o.trees = -1; }));
  EXPECT_TRUE(refused([](OpeningTreeOptions& o) { o.depth = 9; }));
  EXPECT_TRUE(refused([](OpeningTreeOptions& o) { o.pool = 1; }));
  EXPECT_TRUE(refused([](OpeningTreeOptions& o) { o.nu = 0.0; }));
  EXPECT_TRUE(refused([](OpeningTreeOptions& o) { o.radius = std::nan(""); }));
  EXPECT_TRUE(refused([](OpeningTreeOptions& o) { o.subsample = 0.0; }));
  EXPECT_TRUE(refused([](OpeningTreeOptions& o) { o.min_leaf = 0; }));
  EXPECT_TRUE(refused([](OpeningTreeOptions& o) { o.raise = 1.5; }));
  EXPECT_FALSE(refused([](OpeningTreeOptions&) {}));
  OpeningTreeOptions opt;
  vision::ErtLevel lv = pool_of(opt);
  std::mt19937 rng(1);
  const std::vector<float> pixels(10 * lv.pool() - 1, 0.0f);  // one short
  const std::vector<double> target(10, 0.0);
  EXPECT_THROW((void)eval::fit_opening_trees(opt, pixels, target, rng, lv), ConfigError);
}

}  // namespace
