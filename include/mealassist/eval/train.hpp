// Training the default preset's face alignment (vision/align.hpp) from labelled faces: the
// same webcam-like crops as the evaluation, mirrored too; starting windows drawn from where
// the thesis's skin rectangle really lands on those crops; a cascade of ridge regressions;
// a face / not-face score against face-free photos and misplaced windows; an open / closed
// score on the mouth. An edge: reads files (OpenCV), returns the model.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "mealassist/eval/crop.hpp"
#include "mealassist/eval/opening_trees.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/vision/align.hpp"
#include "mealassist/vision/detector.hpp"

namespace dlib {
class shape_predictor;
}

namespace mealassist::eval {

struct TrainOptions {
  std::vector<std::filesystem::path> datasets;   ///< folders with 68-point faces
  std::vector<std::filesystem::path> negatives;  ///< face-free photos or folders of them
  CropConfig crop;
  int limit = 0;             ///< at most this many faces per folder (0 = all), spread evenly
  bool mirror = true;        ///< also train on every crop mirrored
  int starts = 6;            ///< starting windows per crop
  int stages = 3;            ///< global regression stages
  int local_stages = 0;      ///< local stages after them (descriptors around key points)
  double ridge = 0.02;       ///< ridge weight, relative to the mean diagonal of X^T X
  double keep_faces = 0.97;  ///< face threshold: this share of well-aligned training faces pass
  unsigned seed = 7;
  double align_window = 2.5;  ///< AlignModel::window_scale
  int patch = 32, cell = 4;   ///< the face descriptor's sample grid and cell (HogSpec)
  int mouth_patch = 16;       ///< the mouth descriptor's grid (cells of 4)
  double mouth_scale = 1.6;   ///< mouth window side / mouth-corner distance
  /// Extra copies of every crop, each turned (up to +-max_roll_deg about the face centre),
  /// blurred (sigma up to 2 px, on half of them) and with its exposure and colour balance
  /// changed (gain 0.6 .. 1.4, per-channel 0.9 .. 1.1): AFW-like conditions the training
  /// folders lack.
  int augment = 2;
  double max_roll_deg = 30.0;
  /// The share (0..1) of those copies that also get a spoon and its arm drawn across the lower
  /// face (spoon.hpp), their points and opening unchanged: lips and opening learnt with the
  /// spoon in view. 0 draws no random number for it (the copies are those without it).
  double spoon = 0.0;
  /// Drawn faces (io/synthetic_face.hpp) added to the training crops, with random size, roll,
  /// pitch, opening, lighting, skin colour, hair and background; their 68 points are the
  /// mean shape fitted (similarity) to the drawn eyes, nostrils and mouth with its lips opened
  /// to the drawn opening (open_lips), their open label and opening exact. So the demo's and
  /// the synthetic scene's drawn faces are in the model's range.
  int synthetic = 300;
  int skip_fold = -1, folds = 0;  ///< with folds >= 2: leave out the faces of fold skip_fold
  /// The tree cascade (align.hpp ErtLevel) after the stages, trained with dlib's
  /// shape_predictor_trainer from the windows the stages end in; 0 levels = no trees.
  int tree_levels = 12;
  int trees = 300;  ///< trees per level
  int tree_depth = 4;
  int tree_pool = 400;         ///< feature pixels per level
  int tree_starts = 3;         ///< starting windows per crop given to the tree trainer
  int tree_oversampling = 10;  ///< dlib's extra starting shapes per window
  double tree_nu = 0.1;        ///< shrinkage
  int tree_splits = 20;        ///< random split tests per node
  /// The 68-point and the lip trees' leaves in a basis of this many principal directions per
  /// level (vision::ErtLevel::basis; 0: the offsets themselves): the trees read 64 and 32
  /// bytes per leaf instead of 272 and 80. A refitted model's kept trees are compressed too.
  int leaf_components = 32;
  int lip_leaf_components = 16;
  int threads = 2;
  /// The face score also reads the eyes, the nose and the mouth (AlignModel::face_parts).
  bool face_parts = true;
  /// The open score also reads the lip points' shape (AlignModel::open_shape).
  bool open_shape = true;
  /// Train the opening regressor (AlignModel::opening) on the crops whose inner-lip gap /
  /// mouth width is known: folders with human 68-point annotations (not the points a program
  /// gave) and the drawn faces.
  bool opening = true;
  int opening_patch = 32;       ///< its descriptor's grid (cells of 4)
  double opening_scale = 1.0;   ///< its window side / mouth-corner distance
  double opening_ridge = 0.02;  ///< its ridge weight (relative, as ridge)
  /// The opening trees (AlignModel::opening_trees; 0 trees = none), boosted on what the
  /// points' ratio and the regressor leave of the same mouths' true ratio; by default they
  /// only lower the opening (OpeningTreeOptions::raise = 0).
  OpeningTreeOptions opening_trees;
  /// The lip trees (AlignModel::lips; 0 levels = none), trained with dlib's trainer (the tree
  /// depth, pool, shrinkage, split and thread options as the 68-point trees') on the windows
  /// of the trained model's own refined points, lip_scale x the mouth-corner distance.
  int lip_levels = 10;
  int lip_trees = 200;        ///< trees per level
  int lip_oversampling = 10;  ///< dlib's extra starting shapes per window
  /// Mouths with human 68 points open wider than most (a true ratio over 0.15) count up to this
  /// many times in the lip trees' training, ramping from 1 at a ratio of 0.15 to lip_open_weight at
  /// 0.30 and over (lip_copies()): such mouths are a few per cent of the faces, and the trees
  /// read them far too closed. 1 = every mouth once (the shipped model's recipe: the weight
  /// moved the held-out answers no more than a new seed does, docs/evaluation.md).
  int lip_open_weight = 1;
  /// The same weight (lip_copies()) for the opening regressor's and the opening trees' mouths.
  int opening_open_weight = 1;
  double lip_scale = 1.6;  ///< AlignModel::lip_scale
  /// The lip trees learn from the mouths of faces whose 68 points a program gave (the mouth-open
  /// set's, dlib's) too; false: only from human points and drawn faces.
  bool lip_machine_points = true;
  /// Before the open score and the opening regressor, each start's points are refined this
  /// many passes, as the detector refines a found face's (DetectorConfig::align_refine_passes,
  /// the default preset's value).
  int refine_passes = vision::DetectorConfig::defaults().align_refine_passes;
  /// With refit_open: train the scan gates again too (false: the model's gates are kept).
  bool refit_gates = true;
  /// With refit_open: train the face score and its threshold again too, on the crops as they
  /// now are (with `spoon`, faces with a spoon drawn among them), aligned by the model's stages
  /// and trees; false keeps the model's face score.
  bool refit_face = false;
  /// With refit_open: train the lip trees again too (false: the model's lip trees are kept
  /// and only place every start's lips).
  bool refit_lips = true;
  /// Train this many scan gates (0..8; AlignModel::scan_gate; at most the global stages) on the
  /// training crops' own scan windows (and the face-free photos' when given); each one's
  /// threshold lets gate_keep of the crops that still have a good scan window keep their best.
  int scan_gates = 2;
  double gate_keep = 0.99;
  /// When set: this model's stages, trees and face score are kept as they are, and only its
  /// lip trees, open score, opening regressor and scan gate are trained again (on the same crops
  /// and starts as a full training, in the model's window geometry, aligned by the model as at run
  /// time); the stage, tree and face-score options are then not used, the negatives only by the
  /// gate.
  std::filesystem::path refit_open;
};

struct TrainSummary {
  int faces = 0;                    ///< labelled colour faces used
  int samples = 0;                  ///< crops (with mirrors)
  int starts = 0;                   ///< regression samples (crops x starts)
  std::vector<double> stage_error;  ///< after each stage: median nostril+mouth error / IOD
  int face_pos = 0, face_neg = 0;   ///< face-score training windows
  double face_pos_pass = 0.0, face_neg_pass = 0.0;  ///< shares above the threshold (training)
  int gate_crops = 0;                               ///< training crops with a good scan window
  double gate_crop_pass = 0.0;  ///< of those, the share with a good window through every gate
  double gate_bad_pass = 0.0, gate_free_pass = 0.0;  ///< bad / face-free windows through them
  int open_samples = 0;
  double open_train_accuracy = 0.0;
  int opening_samples = 0;           ///< mouths the opening regressor was trained on
  double opening_train_error = 0.0;  ///< its median absolute error on them (training)
  double opening_tree_error = 0.0;   ///< the same with the opening trees (training)
  /// Median over the aligned starts of the 20 lip points' mean error / IOD, before and after
  /// the lip trees (training).
  double lip_error_before = 0.0, lip_error_after = 0.0;
  /// The lip trees' training windows, and as many counted with TrainOptions::lip_open_weight.
  int lip_mouths = 0, lip_mouths_weighted = 0;
  std::vector<std::string> skipped;  ///< files left out, with why
};

/// Trains a model; `log` gets progress lines. Throws mealassist::IoError / ConfigError when a
/// folder cannot be read or there are too few faces (< 20) or no face-free photo.
vision::AlignModel train_alignment(const TrainOptions& opt, TrainSummary& summary,
                                   const std::function<void(const std::string&)>& log);

/// Writes a model file (AlignModel's binary format; io::read_align_model reads it). Throws
/// mealassist::IoError naming the file when it cannot be written.
void write_align_model(const vision::AlignModel& m, const std::filesystem::path& file);

/// Replaces m's tree cascade with a dlib 68-point shape predictor's (same inference: dlib's
/// predictions from a rectangle equal vision::ert_fit's from that rectangle). Throws
/// ConfigError when it is not a 68-point model.
void ert_from_dlib(const dlib::shape_predictor& sp, vision::AlignModel& m);
/// Replaces m's lip trees (AlignModel::lips, lip_mean) with a dlib 20-point shape predictor's
/// (points 48..67 in order): dlib's predictions from a rectangle equal vision::lip_fit's from
/// that square. Throws ConfigError when it is not a 20-point model.
void lips_from_dlib(const dlib::shape_predictor& sp, vision::AlignModel& m);

/// Opens (or closes) a shape's lips to an inner-lip gap / mouth width of `ratio`: the upper lip
/// (outer 49..53, inner 61..63) and the lower (55..59, 65..67) moved apart, half each, across
/// the corners' line, so that the three inner-lip distances across it average ratio x the
/// corner distance; the corners and the mouth centre stay. Nothing moves when the corners meet
/// or ratio is not finite. The drawn faces' training points get their drawn opening so.
void open_lips(vision::Shape68& s, double ratio);

/// How many times a mouth whose true inner-lip gap / mouth width is `ratio` counts in training
/// with an open-mouth weight `weight` (TrainOptions::lip_open_weight, opening_open_weight): 1 up to
/// a ratio of 0.15 (and for an unknown ratio), then rising linearly to `weight` at 0.30 and over.
int lip_copies(double ratio, int weight) noexcept;

/// A drawn face's 68 training points: the mean shape fitted (least-squares similarity) to the
/// drawn pupils, nostrils and mouth centre, its 20 mouth points then moved so their mean is the
/// drawn mouth centre, and its lips opened to the drawn opening (open_lips).
vision::Shape68 drawn_face_points(const vision::Shape68& mean_shape,
                                  const io::SyntheticFaceTruth& t);

/// The 68-point mirror map of the iBUG markup (point k of a mirrored face is point
/// kMirror68[k] of the original).
extern const std::array<int, 68> kMirror68;

}  // namespace mealassist::eval
