// Metrics and the 68-point derivations on hand-made cases.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "mealassist/eval/landmarks.hpp"
#include "mealassist/eval/metrics.hpp"
#include "mealassist/eval/progress.hpp"
#include "mealassist/eval/report.hpp"

using namespace mealassist::eval;

namespace {

// A frontal hand-made face: eye corners 36 (100,100) and 45 (200,100) -> IOD 100; points
// 31..35 at y 160, x 130..170; mouth 48 (120,200) .. 54 (180,200); inner lips apart by `gap`.
Landmarks68 face(float gap = 0.f, float nose_dx = 0.f) {
  Landmarks68 p;
  for (auto& q : p) q = cv::Point2f(150, 150);
  p[36] = {100, 100};
  p[45] = {200, 100};
  p[30] = {150 + nose_dx, 145};
  for (int i = 31; i <= 35; ++i) p[i] = {130.f + 10.f * static_cast<float>(i - 31), 160};
  for (int i = 48; i <= 59; ++i) p[i] = {150, 200};
  p[48] = {120, 200};
  p[54] = {180, 200};
  for (int i = 60; i <= 64; ++i) p[i] = {150, 200 - gap / 2};
  for (int i = 65; i <= 67; ++i) p[i] = {150, 200 + gap / 2};
  p[61] = {140, 200 - gap / 2};
  p[67] = {140, 200 + gap / 2};
  p[63] = {160, 200 - gap / 2};
  p[65] = {160, 200 + gap / 2};
  return p;
}

}  // namespace

TEST(DerivePoints, NostrilsMouthAndIodFromThe68Points) {
  const FacePoints f = derive_points(face());
  EXPECT_FLOAT_EQ(f.nostril_left.x, 135);   // mean of 130, 140
  EXPECT_FLOAT_EQ(f.nostril_right.x, 165);  // mean of 160, 170
  EXPECT_FLOAT_EQ(f.nostril_mid.x, 150);
  EXPECT_FLOAT_EQ(f.nostril_mid.y, 160);
  EXPECT_DOUBLE_EQ(f.iod_px, 100);
  EXPECT_NEAR(f.mouth_centre.y, 200, 1e-4);
  EXPECT_NEAR(f.mouth_open_ratio, 0.0, 1e-9);
}

TEST(DerivePoints, OpenRatioIsTheInnerLipGapOverMouthWidth) {
  EXPECT_NEAR(derive_points(face(12.f)).mouth_open_ratio, 12.0 / 60.0, 1e-6);
  EXPECT_GT(derive_points(face(12.f)).mouth_open_ratio, kMouthOpenRatio);
  EXPECT_LT(derive_points(face(6.f)).mouth_open_ratio, kMouthOpenRatio);
}

TEST(HeadPose, YawFollowsTheNoseAlongTheEyeLineAndBinsName) {
  EXPECT_NEAR(head_pose(face()).yaw_index, 0.0, 1e-9);
  EXPECT_NEAR(head_pose(face(0, 25)).yaw_index, 0.5, 1e-6);    // nose a quarter IOD to the right
  EXPECT_NEAR(head_pose(face(0, -50)).yaw_index, -1.0, 1e-6);  // over the left eye corner
  EXPECT_EQ(yaw_bin(0.1), "yaw frontal");
  EXPECT_EQ(yaw_bin(-0.3), "yaw turned");
  EXPECT_EQ(yaw_bin(0.7), "yaw strong");
  // Eye midpoint (150,100) -> mouth centre (150,200): nose at y 145 -> 0.45.
  EXPECT_NEAR(head_pose(face()).pitch_index, 0.45, 1e-3);
  EXPECT_EQ(pitch_bin(0.45), "pitch level");
  EXPECT_NEAR(head_pose(face()).roll_deg, 0.0, 1e-9);
  EXPECT_EQ(roll_bin(-30), "roll strong");
}

TEST(FaceMatches, NeedsTheCentreOnTheFaceAndAPlausibleSize) {
  const cv::Rect2f truth(100, 100, 100, 120);
  EXPECT_TRUE(face_matches(cv::Rect2f(90, 80, 120, 150), truth));
  EXPECT_FALSE(face_matches(cv::Rect2f(300, 100, 100, 120), truth));  // elsewhere
  EXPECT_FALSE(face_matches(cv::Rect2f(140, 150, 20, 20), truth));    // too small
  EXPECT_FALSE(face_matches(cv::Rect2f(0, 0, 300, 340), truth));      // far too big
}

TEST(Score, NormalisesErrorsByTheInterOcularDistance) {
  GroundTruth t;
  t.face_box = cv::Rect2f(100, 90, 100, 130);
  t.points = derive_points(face());
  t.open = true;
  MethodOutput o;
  o.face = cv::Rect2f(100, 90, 100, 130);
  o.nostril_mid = cv::Point2f(153, 164);  // 5 px off
  o.mouth = cv::Point2f(150, 212);        // 12 px off
  o.open = true;
  const Score s = score(o, t, true);
  EXPECT_TRUE(s.found);
  EXPECT_NEAR(*s.nostril_err_iod, 0.05, 1e-6);
  EXPECT_NEAR(*s.mouth_err_iod, 0.12, 1e-6);
  EXPECT_TRUE(*s.open_pred);
  // No face, no points: nothing measured, "closed" answered.
  const Score none = score(MethodOutput{}, t, true);
  EXPECT_FALSE(none.found);
  EXPECT_FALSE(none.nostril_err_iod.has_value());
  EXPECT_FALSE(*none.open_pred);
  EXPECT_FALSE(score(MethodOutput{}, t, false).open_pred.has_value());
  // Another face (the box elsewhere) with this face's points and "open": not this face's
  // answer, so no point errors and "closed".
  MethodOutput other = o;
  other.face = cv::Rect2f(400, 90, 100, 130);
  const Score wrong = score(other, t, true);
  EXPECT_FALSE(wrong.found);
  EXPECT_FALSE(wrong.nostril_err_iod.has_value());
  EXPECT_FALSE(wrong.mouth_err_iod.has_value());
  EXPECT_FALSE(*wrong.open_pred);
}

TEST(Confusion, AccuracyPrecisionRecallOnAHandCountedCase) {
  Confusion c;
  // 3 open said open, 1 closed said open, 4 closed said closed, 2 open said closed.
  for (int i = 0; i < 3; ++i) c.add(true, true);
  c.add(true, false);
  for (int i = 0; i < 4; ++i) c.add(false, false);
  for (int i = 0; i < 2; ++i) c.add(false, true);
  EXPECT_EQ(c.total(), 10);
  EXPECT_DOUBLE_EQ(c.accuracy(), 0.7);
  EXPECT_DOUBLE_EQ(c.precision(), 0.75);
  EXPECT_DOUBLE_EQ(c.recall(), 0.6);
  EXPECT_TRUE(std::isnan(Confusion{}.accuracy()));
}

TEST(FractionWithin, CountsMissingErrorsAsFailures) {
  EXPECT_DOUBLE_EQ(fraction_within({0.05, 0.10, 0.2}, 4, 0.10), 0.5);
  EXPECT_TRUE(std::isnan(fraction_within({}, 0, 0.1)));
  EXPECT_DOUBLE_EQ(quantile({3, 1, 2}, 0.5), 2);
  EXPECT_DOUBLE_EQ(quantile({1, 2}, 0.25), 1.25);
}

TEST(Summarise, AggregatesFacesOfOneMethod) {
  FaceRecord a, b;
  for (FaceRecord* r : {&a, &b}) {
    r->truth.points = derive_points(face());
    r->truth.open = r == &a;
    r->outputs.resize(1);
  }
  a.scores = {Score{true, 0.05, 0.2, true, std::nullopt}};
  b.scores = {Score{false, std::nullopt, std::nullopt, false, std::nullopt}};
  a.outputs[0].time_ms = 2;
  b.outputs[0].time_ms = 4;
  b.outputs[0].reason = "no_face";
  const MethodSummary s = summarise({&a, &b}, 0);
  EXPECT_EQ(s.faces, 2);
  EXPECT_DOUBLE_EQ(s.found_rate(), 0.5);
  EXPECT_DOUBLE_EQ(s.nostril_within(0.10), 0.5);
  EXPECT_DOUBLE_EQ(s.mouth_within(0.15), 0.0);
  EXPECT_DOUBLE_EQ(s.open.accuracy(), 1.0);
  EXPECT_EQ(s.reasons.at("no_face"), 1);
  EXPECT_DOUBLE_EQ(quantile(s.time_ms, 0.5), 3);
}

// Six faces (truth ratio, the method's ratio; NaN = face not found) counted by hand: errors
// 0.01, 0.03, 0.05, 0.02, 0.00 over the 5 measured (median 0.02); at the 0.15 cut 4 of 6 agree
// (0.14 -> 0.16 is a false "open", the missed 0.30 face a false "closed"); of the 3 clearly
// closed (<= 0.10) are called open: none; 1 of the 2 clearly open (>= 0.20) is.
TEST(SummariseOpening, ErrorsCutAndClearCasesOfTheRatio) {
  MethodSummary s;
  const double nan = std::nan("");
  s.opening = {{0.02, 0.03}, {0.05, 0.08}, {0.10, 0.05}, {0.14, 0.16}, {0.22, 0.22}, {0.30, nan}};
  const OpeningSummary o = summarise_opening(s);
  EXPECT_EQ(o.faces, 6);
  EXPECT_EQ(o.measured, 5);
  EXPECT_NEAR(o.median_err, 0.02, 1e-12);
  EXPECT_EQ(o.cut.tp, 1);  // 0.22
  EXPECT_EQ(o.cut.fp, 1);  // 0.14 said 0.16
  EXPECT_EQ(o.cut.fn, 1);  // 0.30 not found
  EXPECT_EQ(o.cut.tn, 3);
  EXPECT_EQ(o.clear_closed, 3);
  EXPECT_EQ(o.clear_closed_called_open, 0);
  EXPECT_EQ(o.clear_open, 2);
  EXPECT_EQ(o.clear_open_called_open, 1);
  // A stricter cut on the method's ratio turns the false "open" away; the truth stays cut at
  // 0.15, so a cut above 0.22 also calls the open 0.22 mouth closed.
  EXPECT_EQ(summarise_opening(s, 0.17).cut.fp, 0);
  const OpeningSummary strict = summarise_opening(s, 0.23);
  EXPECT_EQ(strict.cut.tp, 0);
  EXPECT_EQ(strict.cut.fn, 2);
  EXPECT_EQ(strict.clear_open_called_open, 0);
  // Both cut alike when asked: the 0.22 mouth is then a true "closed".
  EXPECT_EQ(summarise_opening(s, 0.23, 0.23).cut.tn, 5);
  EXPECT_EQ(summarise_opening(s, 0.23, 0.23).cut.fn, 1);
}

// Five answered faces (truth ratio, the method's open / closed answer) counted by hand: one
// false "open" among the 3 closed (a clearly closed one), one missed open mouth (clearly open).
TEST(SummariseAnswers, CountsTheMethodsOwnAnswersAndTheClearCases) {
  MethodSummary s;
  s.answers = {{0.02, true}, {0.05, false}, {0.14, false}, {0.22, false}, {0.30, true}};
  const OpeningSummary o = summarise_answers(s);
  EXPECT_EQ(o.faces, 5);
  EXPECT_EQ(o.cut.tp, 1);  // 0.30
  EXPECT_EQ(o.cut.fp, 1);  // 0.02 said open
  EXPECT_EQ(o.cut.fn, 1);  // 0.22 said closed
  EXPECT_EQ(o.cut.tn, 2);
  EXPECT_EQ(o.clear_closed, 2);
  EXPECT_EQ(o.clear_closed_called_open, 1);
  EXPECT_EQ(o.clear_open, 2);
  EXPECT_EQ(o.clear_open_called_open, 1);
  EXPECT_TRUE(std::isnan(o.median_err));
  EXPECT_EQ(summarise_answers(s, 0.25).cut.tn, 3);  // the truth cut higher: 0.22 is closed
  EXPECT_EQ(summarise_answers(MethodSummary{}).faces, 0);
}

// Eight labelled mouths (gap ratio, human label) counted by hand: the cut 0.04 agrees on 6 of
// 8 (as do 0.06-0.08; the lowest wins), 0.15 on 5; 3 of the 4 "open" are at or below 0.15. A face
// whose open truth comes from the points, not a label, is left out.
TEST(LabelGapAgreement, FindsTheBestCutOfTheLabelledMouths) {
  const std::vector<std::pair<double, bool>> marks = {{0.025, false}, {0.035, false}, {0.045, true},
                                                      {0.055, false}, {0.085, true},  {0.105, true},
                                                      {0.125, false}, {0.205, true}};
  std::vector<FaceRecord> recs(marks.size() + 1);
  for (std::size_t i = 0; i < recs.size(); ++i) {
    const double ratio = i < marks.size() ? marks[i].first : 0.5;
    recs[i].landmarks = face(static_cast<float>(ratio * 60.0));
    recs[i].truth.open = i < marks.size() ? marks[i].second : false;
    recs[i].open_from_label = i < marks.size();
  }
  std::vector<const FaceRecord*> ptrs;
  for (const auto& r : recs) ptrs.push_back(&r);
  const LabelGapAgreement g = label_gap_agreement(ptrs);
  EXPECT_EQ(g.faces, 8);
  EXPECT_NEAR(g.best_cut, 0.04, 1e-12);
  EXPECT_DOUBLE_EQ(g.best_agreement, 6.0 / 8.0);
  EXPECT_DOUBLE_EQ(g.agreement_at_default, 5.0 / 8.0);
  EXPECT_DOUBLE_EQ(g.open_below_default, 3.0 / 4.0);
  EXPECT_EQ(label_gap_agreement({}).faces, 0);
}

TEST(ProgressBar, DrawsABarOnTtyAndOneLinePerFolderOtherwise) {
  EXPECT_EQ(ProgressBar::render("afw", 5, 10, 2.0, 10), "afw [#####.....] 5/10  50% 2s eta 2s");
  std::ostringstream plain;
  ProgressBar p(plain, false);
  for (int i = 0; i <= 50; ++i) p.update("afw", i, 50);
  p.update("afw", 50, 50);  // the end reported twice: still one line
  for (int i = 0; i <= 7; ++i) p.update("helen", i, 7);
  p.finish();
  // Not a terminal: one line per folder, at its end, nothing while it runs.
  const std::string text = plain.str();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 2) << text;
  EXPECT_EQ(text.find('\r'), std::string::npos);
  EXPECT_EQ(text.find("\x1b"), std::string::npos);
  EXPECT_EQ(text.find("afw"), 0u) << text;
  EXPECT_NE(text.find("50/50 100%"), std::string::npos) << text;
  EXPECT_NE(text.find("helen ["), std::string::npos) << text;
  EXPECT_NE(text.find("7/7 100%"), std::string::npos) << text;
  EXPECT_EQ(text.find(" 1/50"), std::string::npos) << text;
  std::ostringstream tty;
  ProgressBar t(tty, true);
  t.update("x", 0, 2);
  t.update("x", 2, 2);
  t.finish();
  EXPECT_NE(tty.str().find('\r'), std::string::npos);
  EXPECT_NE(tty.str().find("2/2 100%"), std::string::npos);
}

TEST(FormatSeconds, TwoSignificantDigitsAtMostAndNoRawDoubles) {
  EXPECT_EQ(format_seconds(50.7746), "51 s");
  EXPECT_EQ(format_seconds(123.4), "123 s");
  EXPECT_EQ(format_seconds(5.07), "5.1 s");
  EXPECT_EQ(format_seconds(9.96), "10 s");
  EXPECT_EQ(format_seconds(0.4213), "0.42 s");
  EXPECT_EQ(format_seconds(std::nan("")), "-");
}
