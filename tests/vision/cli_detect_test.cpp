// `mealassist detect` end to end: the built binary on the sample, on files, on bad files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>

#include "mealassist/io/synthetic_face.hpp"

namespace {

namespace fs = std::filesystem;

struct CliRun {
  int code;
  std::string out;  // stdout
  std::string err;  // stderr
};

CliRun run(const std::string& args, const fs::path& dir) {
  const fs::path err = dir / "stderr.txt";
  const std::string cmd = std::string(MEALASSIST_BINARY) + " " + args + " 2>" + err.string();
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int status = pclose(p);
  std::ifstream ef(err);
  std::stringstream es;
  es << ef.rdbuf();
  return {WEXITSTATUS(status), out, es.str()};
}

class DetectCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("mealassist_detect_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

std::vector<nlohmann::json> json_lines(const std::string& out) {
  std::vector<nlohmann::json> v;
  std::istringstream is(out);
  for (std::string line; std::getline(is, line);)
    if (!line.empty()) v.push_back(nlohmann::json::parse(line));
  return v;
}

TEST_F(DetectCli, SampleWritesAnnotatedImageAndJsonAndFindsTheOpenMouth) {
  const fs::path out = dir_ / "demo";
  const CliRun r = run("detect --sample --json --out " + out.string(), dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto recs = json_lines(r.out);
  ASSERT_EQ(recs.size(), 1u);
  const auto& j = recs[0];
  EXPECT_EQ(j["reason"], "ok");
  EXPECT_EQ(j["mouth"]["open"], true);
  EXPECT_EQ(j["width"], 640);
  const double nx = j["nostrils"]["centre"][0];
  const double tx = j["truth"]["nostril_left"][0];
  EXPECT_NEAR(nx, tx + 15.0, 1.5);  // the left nostril is 15 px left of the centre
  EXPECT_TRUE(fs::exists(out / "sample_detect.png"));
  EXPECT_TRUE(fs::exists(out / "sample.json"));
  const cv::Mat annotated = cv::imread((out / "sample_detect.png").string());
  EXPECT_EQ(annotated.cols, 640);
  std::ifstream jf(out / "sample.json");
  const auto file_rec = nlohmann::json::parse(jf);
  EXPECT_EQ(file_rec["reason"], "ok");
}

TEST_F(DetectCli, ClosedSampleSaysClosedInTheHumanLine) {
  const CliRun r =
      run("detect --sample --mouth-open 0 --preset thesis --out " + (dir_ / "o").string(), dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("mouth_closed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("CLOSED"), std::string::npos) << r.out;
}

TEST_F(DetectCli, BadFilesAreNamedTheOthersStillProcessedAndExitIsOne) {
  mealassist::io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  const auto face = mealassist::io::render_synthetic_face(p);
  const fs::path good = dir_ / "good.png", grey = dir_ / "grey.png", empty = dir_ / "empty.jpg",
                 junk = dir_ / "junk.png", missing = dir_ / "missing.png";
  ASSERT_TRUE(cv::imwrite(good.string(), face.bgr));
  cv::Mat g;
  cv::cvtColor(face.bgr, g, cv::COLOR_BGR2GRAY);
  ASSERT_TRUE(cv::imwrite(grey.string(), g));
  std::ofstream(empty.string()).close();
  std::ofstream(junk.string()) << "this is not a png";
  const fs::path out = dir_ / "out";
  const CliRun r =
      run("detect " + missing.string() + " " + grey.string() + " " + good.string() + " " +
              empty.string() + " " + junk.string() + " --json --out " + out.string(),
          dir_);
  EXPECT_EQ(r.code, 1);
  for (const auto& f : {missing, grey, empty, junk})
    EXPECT_NE(r.err.find(f.string()), std::string::npos) << f << "\n" << r.err;
  EXPECT_NE(r.err.find("grayscale"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("empty"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(good.string()), std::string::npos) << r.err;
  const auto recs = json_lines(r.out);
  ASSERT_EQ(recs.size(), 5u);
  int ok = 0, errors = 0;
  for (const auto& j : recs) {
    if (j.contains("error")) ++errors;
    if (j.value("reason", "") == "ok") ++ok;
  }
  EXPECT_EQ(ok, 1);
  EXPECT_EQ(errors, 4);
  EXPECT_TRUE(fs::exists(out / "good_detect.png"));
  EXPECT_TRUE(fs::exists(out / "good.json"));
}

TEST_F(DetectCli, UsageErrorsExitTwo) {
  EXPECT_EQ(run("detect", dir_).code, 2);
  const CliRun bad_preset = run("detect --sample --preset fancy --out " + dir_.string(), dir_);
  EXPECT_EQ(bad_preset.code, 2);
  EXPECT_NE(bad_preset.err.find("fancy"), std::string::npos) << bad_preset.err;
  EXPECT_EQ(run("detect --sample --mouth-open 3 --out " + dir_.string(), dir_).code, 2);
  EXPECT_EQ(run("detect --sample --bogus", dir_).code, 2);
  const CliRun help = run("detect --help", dir_);
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--preset"), std::string::npos);
}

}  // namespace
