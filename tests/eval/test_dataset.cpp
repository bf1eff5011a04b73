// Readers of the labelled face formats: 300-W .pts (header / no header, 1-based), dlib
// imglab XML, the mouth-open CSV, and the folder loader's skipping of broken files.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "mealassist/common/error.hpp"
#include "mealassist/eval/dataset.hpp"

namespace fs = std::filesystem;
using namespace mealassist::eval;

namespace {

// 68 points "x y" with x = 10 + i, y = 100 + 2 i (1-based values as in the files).
std::string pts_body(int n = 68) {
  std::ostringstream s;
  for (int i = 0; i < n; ++i) s << (10.5 + i) << ' ' << (100 + 2 * i) << '\n';
  return s.str();
}
std::string pts_with_header(int n = 68) {
  return "version: 1\nn_points:  " + std::to_string(n) + "\n{\n" + pts_body(n) + "}\n";
}

Landmarks68 parse(const std::string& text) {
  std::istringstream in(text);
  return parse_pts(in, "test.pts");
}

std::string what_of(const std::string& text) {
  try {
    parse(text);
  } catch (const mealassist::IoError& e) {
    return e.what();
  }
  return "";
}

class TempDir {
 public:
  TempDir() {
    path_ =
        fs::temp_directory_path() /
        ("mealassist_eval_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }
  void write(const std::string& rel, const std::string& text) const {
    fs::create_directories((path_ / rel).parent_path());
    std::ofstream(path_ / rel) << text;
  }
  void image(const std::string& rel) const {
    fs::create_directories((path_ / rel).parent_path());
    cv::Mat m(120, 160, CV_8UC3, cv::Scalar(60, 110, 170));
    ASSERT_TRUE(cv::imwrite((path_ / rel).string(), m));
  }

 private:
  fs::path path_;
};

}  // namespace

TEST(ParsePts, ReadsTheHeaderFormatAndShiftsToZeroBased) {
  const Landmarks68 p = parse(pts_with_header());
  EXPECT_FLOAT_EQ(p[0].x, 9.5f);
  EXPECT_FLOAT_EQ(p[0].y, 99.0f);
  EXPECT_FLOAT_EQ(p[67].x, 10.5f + 67 - 1);
  EXPECT_FLOAT_EQ(p[67].y, 100.0f + 134 - 1);
}

TEST(ParsePts, ReadsTheHeaderlessFormatIdentically) {
  const Landmarks68 a = parse(pts_with_header());
  const Landmarks68 b = parse(pts_body());
  for (size_t i = 0; i < 68; ++i) EXPECT_EQ(a[i], b[i]) << i;
}

TEST(ParsePts, AcceptsCrLfAndBlankLines) {
  std::string t = pts_body();
  std::string crlf;
  for (char c : t) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  const Landmarks68 p = parse("\n" + crlf + "\n\n");
  EXPECT_FLOAT_EQ(p[5].x, 14.5f);
}

TEST(ParsePts, RejectsWrongCountsNamingTheFile) {
  EXPECT_NE(what_of(pts_body(67)).find("67 points, expected 68"), std::string::npos);
  EXPECT_NE(what_of(pts_body(69)).find("69 points"), std::string::npos);
  EXPECT_NE(what_of(pts_with_header(5)).find("n_points is 5"), std::string::npos);
  EXPECT_NE(what_of(pts_body(67)).find("test.pts"), std::string::npos);
}

TEST(ParsePts, RejectsGarbageWithTheLineNumber) {
  std::string t = pts_body();
  t.replace(t.find("13.5"), 4, "abc");  // point 3 on line 4
  const std::string w = what_of(t);
  EXPECT_NE(w.find("line 4"), std::string::npos) << w;
  EXPECT_NE(what_of("1 2 3\n" + pts_body(67)).find("line 1"), std::string::npos);
  EXPECT_NE(what_of("version: 1\nn_points: 68\n{\n" + pts_body()).find("missing closing"),
            std::string::npos);
  EXPECT_NE(what_of("nan 2\n" + pts_body(67)).find("line 1"), std::string::npos);
  EXPECT_FALSE(what_of("").empty());
}

TEST(ParsePts, RangeChecksNPointsBeforeConvertingIt) {
  for (const char* n : {"2147483648", "-1", "1e300", "4294967364"}) {
    const std::string w =
        what_of(std::string("version: 1\nn_points: ") + n + "\n{\n" + pts_body() + "}\n");
    EXPECT_NE(w.find("line 2: bad n_points '" + std::string(n) + "'"), std::string::npos)
        << n << ": " << w;
  }
}

TEST(ParsePts, EchoesAtMost80EscapedCharactersOfABadLine) {
  const std::string huge(5 << 20, 'z');
  const std::string w = what_of(huge + "\n" + pts_body(67));
  EXPECT_LT(w.size(), 200u) << w.substr(0, 300);
  EXPECT_NE(w.find("... (5242880 bytes)"), std::string::npos) << w;
  const std::string binary = what_of(std::string("\x01\x02\xff\x1b[31m 2\n", 12) + pts_body(67));
  EXPECT_NE(binary.find("\\x01\\x02\\xFF\\x1B[31m"), std::string::npos) << binary;
  for (char c : binary) EXPECT_TRUE(c >= 0x20 && c < 0x7F) << binary;
}

TEST(ParseImglab, ReadsBoxesIgnoreFlagsAndParts) {
  const std::string xml =
      "<?xml version='1.0'?>\n<dataset><name>x</name><images>\n"
      "  <image file='a.jpg'>\n"
      "    <box top='10' left='20' width='30' height='40'/>\n"
      "    <box top=\"1\" left=\"2\" width=\"3\" height=\"4\" ignore='1'/>\n"
      "  </image>\n"
      "  <image file='sub/b.jpg'>\n"
      "    <box top='5' left='6' width='7' height='8'>\n"
      "      <part name='00' x='1' y='2'/>\n      <part name='01' x='3' y='4'/>\n"
      "    </box>\n"
      "  </image>\n"
      "</images></dataset>\n";
  const auto imgs = parse_imglab(xml, "t.xml");
  ASSERT_EQ(imgs.size(), 2u);
  EXPECT_EQ(imgs[0].file, "a.jpg");
  ASSERT_EQ(imgs[0].boxes.size(), 2u);
  EXPECT_EQ(imgs[0].boxes[0].box, cv::Rect2f(20, 10, 30, 40));
  EXPECT_FALSE(imgs[0].boxes[0].ignore);
  EXPECT_TRUE(imgs[0].boxes[1].ignore);
  EXPECT_EQ(imgs[1].file, "sub/b.jpg");
  ASSERT_EQ(imgs[1].boxes.size(), 1u);
  EXPECT_EQ(imgs[1].boxes[0].parts, 2);
}

TEST(ParseImglab, RejectsNonImglabAndBrokenBoxes) {
  EXPECT_THROW(parse_imglab("<opencv_storage/>", "c.xml"), mealassist::IoError);
  EXPECT_THROW(
      parse_imglab("<dataset><images><image file='a'><box top='x' left='1' width='2' height='3'/>"
                   "</image></images></dataset>",
                   "d.xml"),
      mealassist::IoError);
  EXPECT_THROW(
      parse_imglab("<dataset><images><image file='a'><box top='1' left='1' width='0' height='3'/>"
                   "</image></images></dataset>",
                   "e.xml"),
      mealassist::IoError);
}

TEST(ParseMouthOpenCsv, ReadsLabelsAndPointsAndListsBadRows) {
  std::string pts;
  for (int i = 0; i < 136; ++i) pts += (i ? ", " : "") + std::to_string(i);
  const std::string text =
      "filename,smile,mouth_open,points,labeled\n"
      "a.jpg,1,0,\"" +
      pts +
      "\",True\n"
      "b.jpg,0,1,\"1, 2, 3\",True\n"
      "c.jpg,0,maybe,\"" +
      pts +
      "\",True\n"
      "d.jpg,0,1,\"" +
      pts + "\",True\n";
  std::vector<CsvProblem> problems;
  const auto rows = parse_mouth_open_csv(text, "t.csv", problems);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].filename, "a.jpg");
  EXPECT_TRUE(rows[0].smile);
  EXPECT_FALSE(rows[0].mouth_open);
  EXPECT_EQ(rows[0].points[1], cv::Point2f(2, 3));  // 0-based already: no shift
  EXPECT_TRUE(rows[1].mouth_open);
  ASSERT_EQ(problems.size(), 2u);
  EXPECT_EQ(problems[0].line, 3);
  EXPECT_EQ(problems[1].line, 4);
  EXPECT_THROW(parse_mouth_open_csv("a,b\n1,2\n", "x.csv", problems), mealassist::IoError);
}

TEST(LoadDataset, ReadsPtsBesideImagesAndSkipsBrokenFilesByName) {
  TempDir d;
  d.image("faces/a.jpg");
  d.write("faces/a.pts", pts_with_header());
  d.image("faces/b.png");
  d.write("faces/b.pts", pts_body());
  d.image("faces/c.jpg");
  d.write("faces/c.pts", pts_body(12));                             // broken
  d.write("faces/lonely.pts", pts_body());                          // no image
  d.write("faces/calib.xml", "<opencv_storage></opencv_storage>");  // unknown XML
  d.image("faces/unlabelled.jpg");
  d.write("notes.txt", "hello");
  const Dataset ds = load_dataset(d.path());
  ASSERT_EQ(ds.faces.size(), 2u);
  EXPECT_EQ(ds.formats, std::vector<std::string>{"pts"});
  EXPECT_EQ(ds.faces[0].id, "faces/a");
  EXPECT_EQ(ds.faces[0].landmark_source, LandmarkSource::human);
  EXPECT_FLOAT_EQ(ds.faces[0].face_box.x, 9.5f);  // bbox of the 0-based points
  EXPECT_FLOAT_EQ(ds.faces[0].face_box.width, 67.f);
  ASSERT_TRUE(ds.faces[0].mouth_open.has_value());
  EXPECT_EQ(ds.faces[1].image.extension(), ".png");
  ASSERT_EQ(ds.skipped.size(), 3u);
  std::string all;
  for (const auto& s : ds.skipped) all += s.file + ": " + s.reason + "\n";
  EXPECT_NE(all.find("faces/c.pts"), std::string::npos) << all;
  EXPECT_NE(all.find("faces/lonely.pts: no image"), std::string::npos) << all;
  EXPECT_NE(all.find("faces/calib.xml: unknown XML"), std::string::npos) << all;
  EXPECT_EQ(ds.unannotated_images, 2);  // c.jpg (its pts is broken) and unlabelled.jpg
  EXPECT_EQ(ds.other_files, 1);
}

TEST(LoadDataset, ReadsImglabOnceAndTheMouthOpenCsv) {
  TempDir d;
  d.image("x/p.jpg");
  const std::string xml =
      "<dataset><images><image file='p.jpg'><box top='10' left='20' width='30' height='40'/>"
      "<box top='1' left='1' width='9' height='9' ignore='1'/></image></images></dataset>";
  d.write("x/testing.xml", xml);
  d.write("x/testing_with_parts.xml", xml);  // the same boxes again
  std::string pts;
  for (int i = 0; i < 68; ++i)
    pts += (i ? ", " : "") + std::to_string(10 + i) + ", " + std::to_string(20 + i);
  d.image("y/images/00004_0.jpg");
  d.image("y/images/12345_1_0.jpg");
  d.image("y/images/person_0.jpg");  // HELEN crops with one underscore: not selfies
  d.image("y/images/2382SJ8_0.jpg");
  d.image("y/images/01741_12.jpg");
  d.write("y/annotations.csv",
          "filename,smile,mouth_open,points,labeled\n00004_0.jpg,0,1,\"" + pts +
              "\",True\n12345_1_0.jpg,0,0,\"" + pts + "\",True\nmissing.jpg,0,0,\"" + pts +
              "\",True\nperson_0.jpg,0,0,\"" + pts + "\",True\n2382SJ8_0.jpg,0,0,\"" + pts +
              "\",True\n01741_12.jpg,0,0,\"" + pts + "\",True\n");
  const Dataset a = load_dataset(d.path() / "x");
  ASSERT_EQ(a.faces.size(), 1u);  // ignore='1' dropped, duplicate XML read once
  EXPECT_EQ(a.faces[0].face_box, cv::Rect2f(20, 10, 30, 40));
  ASSERT_EQ(a.skipped.size(), 1u);
  EXPECT_NE(a.skipped[0].reason.find("duplicate"), std::string::npos);

  const Dataset b = load_dataset(d.path() / "y");
  ASSERT_EQ(b.faces.size(), 5u);
  EXPECT_EQ(b.faces[2].subset, "helen");   // person_0
  EXPECT_EQ(b.faces[3].subset, "helen");   // 2382SJ8_0
  EXPECT_EQ(b.faces[4].subset, "selfie");  // 01741_12
  EXPECT_EQ(b.formats, std::vector<std::string>{"mouth-open-csv"});
  EXPECT_TRUE(b.faces[0].mouth_open_from_label);
  EXPECT_EQ(b.faces[0].subset, "selfie");
  EXPECT_EQ(b.faces[1].subset, "helen");
  EXPECT_EQ(b.faces[0].landmark_source, LandmarkSource::machine);
  EXPECT_TRUE(*b.faces[0].mouth_open);
  EXPECT_FALSE(*b.faces[1].mouth_open);
  ASSERT_EQ(b.skipped.size(), 1u);
  EXPECT_NE(b.skipped[0].file.find("missing.jpg"), std::string::npos);
}

TEST(LoadDataset, LeavesOutImagesNamedOutsideTheDatasetFolderByName) {
  TempDir d;
  d.image("outside.jpg");  // beside the dataset folder, not in it
  d.image("set/in.jpg");
  d.write("set/faces.xml",
          "<dataset><images><image file='../../../../etc/passwd'><box top='1' left='1' width='9' "
          "height='9'/></image>"
          "<image file='../outside.jpg'><box top='1' left='1' width='9' height='9'/></image>"
          "<image file='/etc/hostname'><box top='1' left='1' width='9' height='9'/></image>"
          "<image file='in.jpg'><box top='1' left='1' width='9' "
          "height='9'/></image></images></dataset>");
  std::string pts;
  for (int i = 0; i < 68; ++i)
    pts += (i ? ", " : "") + std::to_string(10 + i) + ", " + std::to_string(20 + i);
  d.write("set/rows.csv", "filename,mouth_open,points\n../outside.jpg,1,\"" + pts +
                              "\"\nin.jpg,0,\"" + pts + "\"\n");
  const Dataset ds = load_dataset(d.path() / "set");
  ASSERT_EQ(ds.faces.size(), 2u);  // in.jpg from the XML and from the CSV
  for (const auto& f : ds.faces) EXPECT_EQ(f.image.filename(), "in.jpg");
  std::string all;
  for (const auto& s : ds.skipped) all += s.file + ": " + s.reason + "\n";
  for (const char* named :
       {"faces.xml: ../../../../etc/passwd: image named in the XML lies outside the dataset folder",
        "faces.xml: ../outside.jpg: image named in the XML lies outside",
        "faces.xml: /etc/hostname: image named in the XML lies outside",
        "rows.csv: ../outside.jpg: image named in the CSV lies outside"})
    EXPECT_NE(all.find(named), std::string::npos) << named << "\n" << all;
}

TEST(LoadDataset, ThrowsNamingAMissingFolder) {
  try {
    load_dataset("/nonexistent/faces");
    FAIL();
  } catch (const mealassist::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/faces"), std::string::npos);
  }
}

TEST(RealData, ReadsTheSharedFoldersAsDocumented) {
  const fs::path root(MEALASSIST_SHARED_DATA);
  if (!fs::exists(root / "lfpw_300w_sample_superviseddescent"))
    GTEST_SKIP() << "shared data absent: " << root;
  const Dataset lfpw = load_dataset(root / "lfpw_300w_sample_superviseddescent");
  EXPECT_EQ(lfpw.faces.size(), 5u);
  EXPECT_TRUE(lfpw.skipped.empty());
  // image_0001.pts point 36 is "143.511472 240.605877" (1-based).
  EXPECT_NEAR((*lfpw.faces[0].landmarks)[36].x, 142.511472, 1e-4);
  if (fs::exists(root / "dlib_examples_faces")) {
    const Dataset dl = load_dataset(root / "dlib_examples_faces");
    EXPECT_EQ(dl.faces.size(), 43u);  // SOURCE.txt: 18 + 25 boxes
  }
}
