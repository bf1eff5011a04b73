#include "mealassist/eval/opening_trees.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "mealassist/common/error.hpp"

namespace mealassist::eval {

void check(const OpeningTreeOptions& opt) {
  if (opt.trees < 0 || opt.trees > 10000 || opt.depth < 1 || opt.depth > 8 || opt.pool < 2 ||
      opt.pool > 4096 || !(opt.radius > 0 && opt.radius <= 2) || !(opt.nu > 0 && opt.nu <= 1) ||
      opt.splits < 1 || opt.splits > 1000 || opt.min_leaf < 1 ||
      !(opt.subsample > 0 && opt.subsample <= 1) || !(opt.raise >= 0 && opt.raise <= 1)) {
    throw ConfigError(
        "train: opening tree options out of range (--opening-trees 0..10000, "
        "--opening-tree-depth 1..8, --opening-tree-pool 2..4096, --opening-tree-radius (0, 2], "
        "--opening-tree-nu (0, 1], --opening-tree-splits 1..1000, --opening-tree-min-leaf >= 1, "
        "--opening-tree-subsample (0, 1], --opening-tree-raise 0..1)");
  }
}

vision::ErtLevel opening_tree_pool(const OpeningTreeOptions& opt, std::mt19937& rng) {
  check(opt);
  vision::ErtLevel lv;
  lv.depth = opt.depth;
  std::uniform_int_distribution<int> anchor(0, vision::kOpeningAnchors - 1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < opt.pool; ++i) {
    lv.anchor.push_back(static_cast<std::uint8_t>(anchor(rng)));
    const double r = opt.radius * std::sqrt(u(rng)), a = 2 * std::numbers::pi * u(rng);
    lv.delta.push_back({r * std::cos(a), r * std::sin(a)});
  }
  return lv;
}

namespace {

// Grey differences are integers in -255..255: a split's best threshold is found from a
// histogram of them (count and residual sum per difference), in one pass over the node.
constexpr int kDiffs = 511;

struct Split {
  vision::ErtSplit split{0, 1, 1e9f};  // the default sends every sample to the second child
  double gain = 0.0;
};

// The best of opt.splits random pixel pairs for the rows `rows` of the node (residuals `res`),
// each at its best threshold: the largest drop of the squared error, with at least min_leaf
// rows on either side.
Split best_split(const OpeningTreeOptions& opt, std::span<const float> pixels, std::size_t pool,
                 std::span<const std::size_t> rows, std::span<const double> res,
                 std::mt19937& rng) {
  Split best;
  if (rows.size() < 2 * static_cast<std::size_t>(opt.min_leaf)) {
    return best;
  }
  double total = 0;
  for (std::size_t r : rows) {
    total += res[r];
  }
  const double n = static_cast<double>(rows.size());
  const double base = total * total / n;
  std::uniform_int_distribution<std::size_t> pick(0, pool - 1);
  std::array<int, kDiffs> count{};
  std::array<double, kDiffs> sum{};
  for (int k = 0; k < opt.splits; ++k) {
    const std::size_t a = pick(rng);
    std::size_t b = pick(rng);
    if (b == a) {
      b = (a + 1) % pool;
    }
    count.fill(0);
    sum.fill(0.0);
    for (std::size_t r : rows) {
      const int d = static_cast<int>(pixels[r * pool + a] - pixels[r * pool + b]) + 255;
      ++count[static_cast<std::size_t>(std::clamp(d, 0, kDiffs - 1))];
      sum[static_cast<std::size_t>(std::clamp(d, 0, kDiffs - 1))] += res[r];
    }
    // The rows with difference > t go to the first child: scan t from the top down.
    int n_hi = 0;
    double s_hi = 0;
    for (int d = kDiffs - 1; d > 0; --d) {
      n_hi += count[static_cast<std::size_t>(d)];
      s_hi += sum[static_cast<std::size_t>(d)];
      const int n_lo = static_cast<int>(rows.size()) - n_hi;
      if (n_hi < opt.min_leaf || count[static_cast<std::size_t>(d)] == 0) {
        continue;
      }
      if (n_lo < opt.min_leaf) {
        break;
      }
      const double s_lo = total - s_hi;
      const double gain = s_hi * s_hi / n_hi + s_lo * s_lo / n_lo - base;
      if (gain > best.gain) {
        best.gain = gain;
        best.split = {static_cast<std::uint16_t>(a), static_cast<std::uint16_t>(b),
                      static_cast<float>(d - 255) - 0.5f};
      }
    }
  }
  return best;
}

}  // namespace

std::vector<double> fit_opening_trees(const OpeningTreeOptions& opt, std::span<const float> pixels,
                                      std::span<const double> target, std::mt19937& rng,
                                      vision::ErtLevel& lv) {
  check(opt);
  const std::size_t pool = lv.pool(), rows = target.size();
  if (pool < 2 || pixels.size() != rows * pool || lv.depth != opt.depth) {
    throw ConfigError("train: opening trees: " + std::to_string(pixels.size()) + " pixels for " +
                      std::to_string(rows) + " rows of " + std::to_string(pool) +
                      ", or a depth other than the options'");
  }
  const std::size_t per = (std::size_t{1} << lv.depth) - 1, leaves = per + 1;
  lv.splits.clear();
  std::vector<float> values;  // the trees' leaves, as floats until set_leaves
  std::vector<double> res(target.begin(), target.end()), fit(rows, 0.0);
  std::vector<std::size_t> all(rows);
  for (std::size_t r = 0; r < rows; ++r) {
    all[r] = r;
  }
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int t = 0; t < opt.trees; ++t) {
    // The rows this tree is fitted on, and per node the rows that reach it.
    std::vector<std::vector<std::size_t>> at(per + leaves);
    for (std::size_t r : all) {
      if (opt.subsample >= 1 || u(rng) < opt.subsample) {
        at[0].push_back(r);
      }
    }
    for (std::size_t node = 0; node < per; ++node) {
      const Split s = best_split(opt, pixels, pool, at[node], res, rng);
      lv.splits.push_back(s.split);
      for (std::size_t r : at[node]) {
        at[s.split.child(node, pixels.data() + r * pool)].push_back(r);
      }
      at[node] = {};
    }
    for (std::size_t k = 0; k < leaves; ++k) {
      double s = 0;
      for (std::size_t r : at[per + k]) {
        s += res[r];
      }
      const std::size_t n = at[per + k].size();
      values.push_back(n ? static_cast<float>(opt.nu * s / static_cast<double>(n)) : 0.0f);
    }
    // Every row moves by its leaf (the rows left out of the fit too).
    const std::size_t tree = static_cast<std::size_t>(t);
    for (std::size_t r = 0; r < rows; ++r) {
      const float v = values[tree * leaves + lv.reached_leaf(tree, pixels.data() + r * pool)];
      res[r] -= v;
    }
  }
  lv.set_leaves(values);
  for (std::size_t r = 0; r < rows; ++r) {
    fit[r] = vision::opening_tree_sum(lv, pixels.subspan(r * pool, pool));
  }
  return fit;
}

}  // namespace mealassist::eval
