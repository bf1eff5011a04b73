// Readers for the labelled face data in ../shared/data: 300-W .pts (with or without the
// "version / n_points / { }" header, 1-based -> 0-based pixels), dlib imglab XML face boxes,
// and the mouth-open CSV of helen_mouth_open_fantopop. load_dataset() finds which formats a
// folder holds; unreadable or unknown annotation files are listed by name and skipped.
#pragma once

#include <filesystem>
#include <istream>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mealassist/eval/landmarks.hpp"

namespace mealassist::eval {

/// Parses a 300-W .pts stream (68 points). `name` is used in error messages. The file's
/// 1-based coordinates are shifted by -1 to 0-based pixels. Throws mealassist::IoError
/// naming the file and line on a missing/extra point, a non-number, or a wrong n_points.
Landmarks68 parse_pts(std::istream& in, const std::string& name);
Landmarks68 read_pts(const std::filesystem::path& file);

/// One box of a dlib imglab XML file (pixels, as written; imglab uses 0-based pixels).
struct ImglabBox {
  cv::Rect2f box;
  bool ignore = false;  ///< ignore='1': a face too hard to count
  int parts = 0;        ///< <part> children (machine landmarks in the dlib example files)
};
struct ImglabImage {
  std::string file;  ///< as written in the XML (relative to the XML's folder)
  std::vector<ImglabBox> boxes;
};
/// Parses an imglab <dataset><images><image file=..><box top left width height/>...
/// Throws mealassist::IoError naming the file when it is not an imglab dataset.
std::vector<ImglabImage> parse_imglab(const std::string& xml_text, const std::string& name);

/// One row of the mouth-open CSV (columns filename, smile, mouth_open, points, labeled).
struct MouthOpenRow {
  std::string filename;
  bool smile = false;
  bool mouth_open = false;  ///< human label
  Landmarks68 points{};     ///< dlib output (0-based), NOT ground truth
};
struct CsvProblem {
  int line = 0;
  std::string reason;
};
/// Parses the CSV text; rows that cannot be read go to `problems` (line number, reason).
/// Throws mealassist::IoError when the header lacks filename / mouth_open / points.
std::vector<MouthOpenRow> parse_mouth_open_csv(const std::string& text, const std::string& name,
                                               std::vector<CsvProblem>& problems);

/// Who made a face's landmarks.
enum class LandmarkSource { none, human, machine };

/// One annotated face of a dataset.
struct FaceSample {
  std::string id;  ///< unique within the dataset, e.g. "134212_1" or "x.jpg#2"
  std::filesystem::path image;
  cv::Rect2f face_box;                   ///< pixels: landmark bounding box or the human box
  std::optional<Landmarks68> landmarks;  ///< 0-based pixels
  LandmarkSource landmark_source = LandmarkSource::none;
  std::optional<bool> mouth_open;      ///< human label, or human landmarks' gap ratio > 0.15
  bool mouth_open_from_label = false;  ///< true: a person's label; false: derived from points
  std::string subset;                  ///< e.g. "selfie" / "helen" for the mouth-open set
};

struct SkippedFile {
  std::string file;  ///< path relative to the dataset folder (with ":line" for CSV rows)
  std::string reason;
};

/// A folder of labelled faces, in a stable (sorted) order.
struct Dataset {
  std::string name;  ///< folder name
  std::filesystem::path root;
  std::vector<std::string> formats;  ///< "pts", "imglab-xml", "mouth-open-csv"
  std::vector<FaceSample> faces;
  std::vector<SkippedFile> skipped;  ///< broken or unknown annotation files, duplicates
  int unannotated_images = 0;        ///< image files no annotation refers to
  int other_files = 0;               ///< files that are neither images nor annotations
};

/// The photo a face comes from, for splitting: the file-name part of its id up to the first
/// '_' ("images_and_pts/134212_2" -> "134212", "1079156334_1_0.jpg" -> "1079156334"), so the
/// faces of one photo share a fold.
std::string photo_key(const FaceSample& f);
/// Why a face's annotation cannot be right in a photo of this size ("" when it can be): its
/// box must be finite, have its centre in the photo and be at most twice the photo's size (the
/// crop window is three face widths, so a larger box is broken annotation whose window would
/// not fit in memory); its points must be finite and give an inter-ocular distance of at least
/// a pixel (errors are divided by it). evaluate and train leave such faces out by name.
std::string face_annotation_problem(const FaceSample& f, cv::Size photo);
/// Fold 0 .. n-1 of a face: FNV-1a hash of photo_key modulo n (stable across runs and builds).
int fold_of(const FaceSample& f, int n);
/// Parses "K/N" (0 <= K < N <= 100); throws mealassist::UsageError naming `flag` otherwise.
std::pair<int, int> parse_fold(const std::string& text, const std::string& flag);

/// Reads every annotation under `dir` (recursively). Throws mealassist::IoError when `dir` is
/// not a readable folder; a folder without any known annotation gives an empty `faces`.
Dataset load_dataset(const std::filesystem::path& dir);

}  // namespace mealassist::eval
