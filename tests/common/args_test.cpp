#include "mealassist/common/args.hpp"

#include <gtest/gtest.h>

#include "mealassist/common/error.hpp"

using mealassist::Args;
using mealassist::UsageError;

TEST(Args, SplitsFlagsValuesAndPositionals) {
  Args a({"a.jpg", "--out", "dir", "--json", "--preset=thesis", "b.jpg"}, {"out", "preset"},
         {"json"});
  EXPECT_EQ(a.positional(), (std::vector<std::string>{"a.jpg", "b.jpg"}));
  EXPECT_EQ(a.get_or("out", "x"), "dir");
  EXPECT_EQ(a.get_or("preset", "x"), "thesis");
  EXPECT_TRUE(a.has("json"));
  EXPECT_FALSE(a.has("missing"));
}

TEST(Args, RejectsUnknownFlagsAndMissingValues) {
  EXPECT_THROW(Args({"--nope"}, {}, {}), UsageError);
  EXPECT_THROW(Args({"--out"}, {"out"}, {}), UsageError);
  EXPECT_THROW(Args({"--json=1"}, {}, {"json"}), UsageError);
}

TEST(Args, ParsesNumbersAndNamesTheFlagOnGarbage) {
  Args a({"--z", "12.5", "--n", "7", "--bad", "1x"}, {"z", "n", "bad"}, {});
  EXPECT_DOUBLE_EQ(a.get_double("z", 0), 12.5);
  EXPECT_EQ(a.get_int("n", 0), 7);
  EXPECT_EQ(a.get_int("missing", 3), 3);
  try {
    a.get_double("bad", 0);
    FAIL() << "expected UsageError";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("--bad"), std::string::npos);
  }
  Args inf({"--z", "inf"}, {"z"}, {});
  EXPECT_THROW(inf.get_double("z", 0), UsageError);
}

TEST(Args, ShortAliasesMapToLongFlags) {
  Args a({"-o", "calib.yaml"}, {"output"}, {}, {{"-o", "--output"}});
  EXPECT_EQ(a.get_or("output", ""), "calib.yaml");
}

TEST(Args, AValueFlagGivenTwiceIsAUsageErrorUnlessRepeatable) {
  try {
    Args({"--pos", "12000", "--pos", "7500"}, {"pos"}, {});
    FAIL() << "expected UsageError";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("--pos given more than once"), std::string::npos);
  }
  Args a({"--dataset", "a", "--dataset=b"}, {"dataset"}, {}, {}, {"dataset"});
  EXPECT_EQ(a.get_all("dataset"), (std::vector<std::string>{"a", "b"}));
}
