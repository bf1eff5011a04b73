// The evaluation run: every face of every dataset folder cropped like a webcam frame, every
// method run on the same crop, scored against the ground truth; face-free photos for false
// faces. This is the edge that reads files; the numbers come from metrics.hpp.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "mealassist/eval/crop.hpp"
#include "mealassist/eval/dataset.hpp"
#include "mealassist/eval/methods.hpp"
#include "mealassist/eval/metrics.hpp"

namespace mealassist::eval {

struct EvalOptions {
  CropConfig crop;
  int limit = 0;  ///< at most this many faces per folder (0 = all), taken evenly across the folder
  int fold = -1, folds = 0;  ///< with folds >= 2: only the faces of fold `fold` (fold_of)
  std::vector<std::filesystem::path> face_free;  ///< photos with no human face
  /// Draw a spoon and its arm (spoon.hpp) on every crop of a face with 68 points, seeded by the
  /// face's id; those faces get the condition "spoon drawn".
  bool spoon = false;
};

/// One face, one crop, every method.
struct FaceRecord {
  std::string id;
  std::filesystem::path image;
  std::string subset;
  CropTransform crop;
  GroundTruth truth;                     ///< in crop pixels
  std::optional<Landmarks68> landmarks;  ///< in crop pixels
  LandmarkSource landmark_source = LandmarkSource::none;
  bool open_from_label = false;
  std::optional<HeadPose> pose;
  double face_red_median = 0.0;    ///< median R (0..255) in the middle of the truth box
  double thesis_skin_share = 0.0;  ///< share of truth-box pixels passing the thesis skin rule
  /// Darkness of the true nostrils: for each nostril the minimum R within max(2, 0.04 IOD) px
  /// of its truth point; the larger (brighter) of the two. -1 without truth points.
  int nostril_min_red = -1;
  std::vector<std::string> conditions;  ///< "mouth open", "yaw frontal", "light bright", ...
  std::vector<MethodOutput> outputs;    ///< one per method, in EvalRun::methods order
  std::vector<Score> scores;
};

/// One dataset folder.
struct FolderRun {
  Dataset dataset;
  std::vector<FaceRecord> faces;
  int considered = 0;        ///< faces taken (after --limit)
  int grayscale_images = 0;  ///< distinct photos without colour (their faces left out)
  int grayscale_faces = 0;
  std::vector<SkippedFile> unreadable;  ///< images that failed to decode
  /// Faces left out by name (file = the face id): a box that does not fit its photo, an
  /// inter-ocular distance under a pixel, a crop that could not be made.
  std::vector<SkippedFile> bad_faces;
  double seconds = 0.0;
};

/// One view of a face-free photo.
struct FaceFreeRecord {
  std::string image;  ///< file name
  int view = 0;       ///< 0 = whole, 1..4 = quarters
  CropTransform crop;
  std::vector<int> faces;  ///< faces reported, per method
  std::vector<double> time_ms;
};

struct MethodInfo {
  std::string name;
  bool has_nostrils = false;
  bool has_open = false;
  bool is_vision = false;  ///< mealassist's own detector (a preset)
};

struct EvalRun {
  EvalOptions options;
  std::vector<MethodInfo> methods;
  std::vector<FolderRun> folders;
  std::vector<FaceFreeRecord> face_free;
  std::vector<SkippedFile> face_free_problems;
  double seconds = 0.0;
};

/// Called as work proceeds: stage label, items done, items in this stage.
using ProgressFn = std::function<void(const std::string& stage, int done, int total)>;

/// `dirs`: dataset folders; a folder holding no annotation of its own but several annotated
/// subfolders (like ../shared/data) is split into them. Methods run in the given order.
/// Throws mealassist::IoError when a folder does not exist.
EvalRun run_evaluation(const std::vector<std::filesystem::path>& dirs, const EvalOptions& options,
                       std::vector<std::unique_ptr<Method>>& methods,
                       const std::vector<bool>& is_vision, const ProgressFn& progress);

/// Expands `dirs` as run_evaluation does (collections split into annotated subfolders).
std::vector<std::filesystem::path> expand_dataset_dirs(
    const std::vector<std::filesystem::path>& dirs);

/// The documented face-free list: OpenCV sample photos (Debian opencv-doc) checked by eye to
/// hold no human face. Names only; join with the samples folder.
const std::vector<std::string>& default_face_free_names();

}  // namespace mealassist::eval
