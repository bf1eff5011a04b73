#include "mealassist/eval/leaf_basis.hpp"

#include <algorithm>
#include <opencv2/core.hpp>

namespace mealassist::eval {

double compress_leaves(vision::ErtLevel& lv, std::size_t offsets, int components) {
  if (lv.components > 0 || components <= 0 || static_cast<std::size_t>(components) >= offsets ||
      offsets == 0 || lv.leaves.size() % offsets != 0 || lv.leaves.empty())
    return 0.0;
  const int n = static_cast<int>(lv.leaves.size() / offsets), len = static_cast<int>(offsets);
  cv::Mat leaves(n, len, CV_64F);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < len; ++j)
      leaves.at<double>(i, j) =
          lv.leaf(static_cast<std::size_t>(i) * offsets + static_cast<std::size_t>(j));
  cv::Mat w, u, vt;
  cv::SVD::compute(leaves, w, u, vt);
  const int k = std::min(components, vt.rows);
  const cv::Mat basis = vt.rowRange(0, k);  // k x len, orthonormal rows
  const cv::Mat coef = leaves * basis.t();  // n x k
  const double whole = cv::norm(leaves);
  const double lost = whole > 0 ? cv::norm(leaves - coef * basis) / whole : 0.0;
  std::vector<float> c(static_cast<std::size_t>(n) * static_cast<std::size_t>(k));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < k; ++j)
      c[static_cast<std::size_t>(i) * static_cast<std::size_t>(k) + static_cast<std::size_t>(j)] =
          static_cast<float>(coef.at<double>(i, j));
  lv.set_leaves(c);
  lv.components = k;
  lv.basis.clear();
  for (int r = 0; r < k; ++r)
    for (int j = 0; j < len; ++j) lv.basis.push_back(static_cast<float>(basis.at<double>(r, j)));
  return lost;
}

double compress_leaves(std::vector<vision::ErtLevel>& levels, std::size_t offsets, int components) {
  double worst = 0.0;
  for (vision::ErtLevel& lv : levels)
    worst = std::max(worst, compress_leaves(lv, offsets, components));
  return worst;
}

}  // namespace mealassist::eval
