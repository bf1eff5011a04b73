// Photo-grouped folds (eval/dataset.hpp): photo_key, fold_of and parse_fold, which
// `mealassist train --skip-fold` and `mealassist evaluate --fold` share.
#include <gtest/gtest.h>

#include <cstdint>
#include <set>
#include <string>

#include "mealassist/common/error.hpp"
#include "mealassist/eval/dataset.hpp"

namespace {

using mealassist::UsageError;
using mealassist::eval::FaceSample;
using mealassist::eval::fold_of;
using mealassist::eval::parse_fold;
using mealassist::eval::photo_key;

FaceSample face(const std::string& id) {
  FaceSample f;
  f.id = id;
  return f;
}

TEST(PhotoKey, IsTheFileNameUpToTheFirstUnderscore) {
  EXPECT_EQ(photo_key(face("images_and_pts/134212_2")), "134212");
  EXPECT_EQ(photo_key(face("134212_1")), "134212");
  EXPECT_EQ(photo_key(face("1079156334_1_0.jpg")), "1079156334");
  EXPECT_EQ(photo_key(face("a/b/c/image_0042")), "image");
  // No underscore: the whole file name; folders are never part of the key.
  EXPECT_EQ(photo_key(face("x.jpg#2")), "x.jpg#2");
  EXPECT_EQ(photo_key(face("trainset/x.jpg")), "x.jpg");
  EXPECT_EQ(photo_key(face("dir_with_underscore/77_3")), "77");
  EXPECT_EQ(photo_key(face("")), "");
}

TEST(FoldOf, FacesOfOnePhotoShareAFold) {
  for (int n : {2, 3, 5, 10, 100}) {
    const int a = fold_of(face("images_and_pts/134212_1"), n);
    EXPECT_EQ(a, fold_of(face("images_and_pts/134212_2"), n)) << n;
    EXPECT_EQ(a, fold_of(face("other_folder/134212_7"), n)) << n;
    EXPECT_GE(a, 0);
    EXPECT_LT(a, n);
  }
}

TEST(FoldOf, IsStableAndInRangeAndSplitsMadeUpIdsBothWays) {
  // FNV-1a of "134212" mod 2, written out: the same number in every run and build.
  std::uint32_t h = 2166136261u;
  for (unsigned char c : std::string("134212")) h = (h ^ c) * 16777619u;
  EXPECT_EQ(fold_of(face("134212_1"), 2), static_cast<int>(h % 2u));
  EXPECT_EQ(fold_of(face("134212_1"), 7), static_cast<int>(h % 7u));
  std::set<int> seen;
  int in_fold0 = 0;
  for (int i = 0; i < 20; ++i) {
    const FaceSample f = face("photos/" + std::to_string(1000 + 37 * i) + "_1");
    const int k = fold_of(f, 2);
    ASSERT_GE(k, 0);
    ASSERT_LT(k, 2);
    EXPECT_EQ(k, fold_of(f, 2));  // repeatable
    seen.insert(k);
    in_fold0 += k == 0;
  }
  EXPECT_EQ(seen.size(), 2u) << "all 20 photos in one fold";
  EXPECT_GT(in_fold0, 0);
  EXPECT_LT(in_fold0, 20);
}

std::string fold_error(const std::string& text) {
  try {
    (void)parse_fold(text, "--my-fold");
  } catch (const UsageError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("wrong exception type: ") + e.what();
  }
  return "";
}

TEST(ParseFold, ReadsKOfN) {
  EXPECT_EQ(parse_fold("0/2", "--fold"), std::make_pair(0, 2));
  EXPECT_EQ(parse_fold("1/2", "--fold"), std::make_pair(1, 2));
  EXPECT_EQ(parse_fold("4/5", "--fold"), std::make_pair(4, 5));
  EXPECT_EQ(parse_fold("99/100", "--fold"), std::make_pair(99, 100));
}

TEST(ParseFold, RejectsBadTextWithAUsageErrorNamingTheFlag) {
  for (const char* bad : {"2/2", "-1/2", "1/1", "0/1", "x/2", "1/2x", "1x/2", "", "1", "/2", "1/",
                          "0/101", "1/2/3"}) {
    const std::string e = fold_error(bad);
    EXPECT_NE(e.find("--my-fold"), std::string::npos) << "'" << bad << "': " << e;
    EXPECT_EQ(e.find("wrong exception"), std::string::npos) << "'" << bad << "': " << e;
  }
}

}  // namespace
