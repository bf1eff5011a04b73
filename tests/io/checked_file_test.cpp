// Reading the files the program is given: only regular files, never past a size limit, and
// markup nested no deeper than OpenCV's parser survives.
#include "mealassist/io/checked_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>
#include <string>

#include "common/temp_dir.hpp"
#include "mealassist/common/error.hpp"

namespace {

using namespace mealassist;

class CheckedFile : public test::TempDirTest {
 protected:
  CheckedFile() : TempDirTest("checked_file") {}
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
};

std::string io_error(const std::string& path, std::uintmax_t max_bytes) {
  try {
    (void)io::read_regular_file(path, "test file", max_bytes);
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}

TEST_F(CheckedFile, AFifoADeviceAndAFolderAreRefusedWithoutBlocking) {
  ASSERT_EQ(::mkfifo(file("fifo").c_str(), 0600), 0);
  for (const std::string& p : {file("fifo"), std::string("/dev/zero")}) {
    const std::string msg = io_error(p, 1000);
    EXPECT_NE(msg.find("test file '" + p + "'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("not a regular file"), std::string::npos) << msg;
  }
  EXPECT_NE(io_error(dir_.string(), 1000).find("is a directory"), std::string::npos);
  EXPECT_NE(io_error(file("missing"), 1000).find("no such file"), std::string::npos);
  EXPECT_NE(io::regular_file_problem(file("fifo"), 1000).find("not a regular file"),
            std::string::npos);
}

TEST_F(CheckedFile, AFileOverItsLimitIsRefusedAndOneAtTheLimitIsRead) {
  std::ofstream(file("f")) << std::string(100, 'x');
  EXPECT_EQ(io::read_regular_file(file("f"), "test file", 100).size(), 100u);
  const std::string msg = io_error(file("f"), 99);
  EXPECT_NE(msg.find("larger than 99 bytes"), std::string::npos) << msg;
  // A /proc file reports size 0 but is still bounded while reading.
  EXPECT_NE(io_error("/proc/self/maps", 10).find("larger than 10 bytes"), std::string::npos);
}

TEST(MarkupNesting, ACalibrationPassesAndDeepBracketsElementsOrIndentationDoNot) {
  const std::string calib =
      "%YAML:1.0\n---\nK_left: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
      "   data: [ 1., 0., 2., # comment [[[[\n       -3., 4., 5. ]\nname: \"[[[[[[\"\n"
      "angle_model:\n   camera1_right:\n      alpha_deg: 60.\n";
  EXPECT_EQ(io::markup_nesting_problem(calib), "");
  const std::string deep =
      "%YAML:1.0\na: " + std::string(50000, '[') + std::string(50000, ']') + "\n";
  const std::string msg = io::markup_nesting_problem(deep);
  EXPECT_NE(msg.find("deeper than 64 levels"), std::string::npos) << msg;
  std::string xml = "<?xml version=\"1.0\"?>\n<opencv_storage>";
  for (int i = 0; i < 100; ++i) xml += "<a>";
  EXPECT_NE(io::markup_nesting_problem(xml).find("XML elements"), std::string::npos);
  EXPECT_EQ(io::markup_nesting_problem("<a><b/><c></c><d x='1'/></a>", 2), "");
  EXPECT_NE(
      io::markup_nesting_problem("a:\n" + std::string(300, ' ') + "b: 1\n").find("indentation"),
      std::string::npos);
}

}  // namespace
