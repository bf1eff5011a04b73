// `mealassist detect` end to end: the built binary on the sample, on files, on bad files.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "common/image_bytes.hpp"
#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/vision/align.hpp"

namespace {

namespace fs = std::filesystem;

using mealassist::test::CliResult;

CliResult run(const std::string& args) { return mealassist::test::run_cli(args); }

class DetectCli : public mealassist::test::TempDirTest {
 protected:
  DetectCli() : TempDirTest("detect") {}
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
  const CliResult r = run("detect --sample --json --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto recs = json_lines(r.out);
  ASSERT_EQ(recs.size(), 1u);
  const auto& j = recs[0];
  EXPECT_EQ(j["reason"], "ok");
  EXPECT_EQ(j["mouth"]["open"], true);
  EXPECT_EQ(j["width"], 640);
  EXPECT_EQ(j["preset"], "default");
  // The default preset's nostril and mouth points come from the learned alignment (300-W
  // markup: nose base points 31..35, mean of the lip points), not from the drawn dark blobs:
  // each must lie nearer its drawn feature than the other (within half the drawn
  // nostril-to-mouth distance, 39 px here). The blob pipeline's sub-pixel centroids are
  // checked through the CLI with --preset thesis below.
  const double tcx =
      (j["truth"]["nostril_left"][0].get<double>() + j["truth"]["nostril_right"][0].get<double>()) /
      2.0;
  const double tcy = j["truth"]["nostril_left"][1];
  const double tmx = j["truth"]["mouth_centre"][0], tmy = j["truth"]["mouth_centre"][1];
  const double half_gap = 0.5 * std::hypot(tmx - tcx, tmy - tcy);
  const double nx = j["nostrils"]["centre"][0], ny = j["nostrils"]["centre"][1];
  EXPECT_LT(std::hypot(nx - tcx, ny - tcy), half_gap) << j["nostrils"].dump();
  const double mx = j["mouth"]["centre"][0], my = j["mouth"]["centre"][1];
  EXPECT_LT(std::hypot(mx - tmx, my - tmy), half_gap) << j["mouth"].dump();
  EXPECT_LT(j["nostrils"]["left"][0].get<double>(), j["nostrils"]["right"][0].get<double>());
  EXPECT_TRUE(fs::exists(out / "sample_detect.png"));
  EXPECT_TRUE(fs::exists(out / "sample.json"));
  const cv::Mat annotated = cv::imread((out / "sample_detect.png").string());
  EXPECT_EQ(annotated.cols, 640);
  std::ifstream jf(out / "sample.json");
  const auto file_rec = nlohmann::json::parse(jf);
  EXPECT_EQ(file_rec["reason"], "ok");
}

TEST_F(DetectCli, ThesisPresetSampleFindsTheDrawnNostrilsToAPixel) {
  const CliResult r = run("detect --sample --json --preset thesis --out " + (dir_ / "t").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto recs = json_lines(r.out);
  ASSERT_EQ(recs.size(), 1u);
  const auto& j = recs[0];
  EXPECT_EQ(j["reason"], "ok");
  EXPECT_EQ(j["preset"], "thesis");
  const double nx = j["nostrils"]["centre"][0];
  const double tx = j["truth"]["nostril_left"][0];
  EXPECT_NEAR(nx, tx + 15.0, 1.5);  // the left nostril is 15 px left of the centre
}

TEST_F(DetectCli, ClosedSampleSaysClosedInTheHumanLine) {
  const CliResult r =
      run("detect --sample --mouth-open 0 --preset thesis --out " + (dir_ / "o").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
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
  const CliResult r =
      run("detect " + missing.string() + " " + grey.string() + " " + good.string() + " " +
          empty.string() + " " + junk.string() + " --json --out " + out.string());
  EXPECT_EQ(r.exit_code, 1);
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

// --set changes the preset's fields: a skin rule no pixel passes finds no skin where the
// thesis preset as shipped finds the drawn one; bad settings are usage errors naming them.
TEST_F(DetectCli, SetChangesAFieldOfThePresetAndBadSettingsExitTwo) {
  const std::string base = "detect --sample --json --preset thesis --out " + (dir_ / "s").string();
  const CliResult as_is = run(base);
  ASSERT_EQ(as_is.exit_code, 0) << as_is.err;
  EXPECT_EQ(json_lines(as_is.out).at(0)["reason"], "ok");
  const CliResult no_skin = run(base + " --set skin.r_max=1 --set skin.g_max=1");
  ASSERT_EQ(no_skin.exit_code, 0) << no_skin.err;
  EXPECT_EQ(json_lines(no_skin.out).at(0)["reason"], "no_skin");
  EXPECT_EQ(json_lines(no_skin.out).at(0)["settings"].size(),
            2u);  // the record says what was changed
  EXPECT_FALSE(json_lines(as_is.out).at(0).contains("settings"));
  for (const auto& [arg, says] : std::vector<std::pair<std::string, std::string>>{
           {"--set bogus=1", "bogus"},
           {"--set align_search_keep=x", "whole number"},
           {"--set align_search_keep=99", "(preset thesis): detector config: align_search_keep"},
           {"--set noequals", "NAME=VALUE"}}) {
    const CliResult r = run(base + " " + arg);
    EXPECT_EQ(r.exit_code, 2) << arg << "\n" << r.err;
    EXPECT_NE(r.err.find(says), std::string::npos) << arg << "\n" << r.err;
  }
}

TEST_F(DetectCli, UsageErrorsExitTwo) {
  EXPECT_EQ(run("detect").exit_code, 2);
  const CliResult bad_preset = run("detect --sample --preset fancy --out " + dir_.string());
  EXPECT_EQ(bad_preset.exit_code, 2);
  EXPECT_NE(bad_preset.err.find("fancy"), std::string::npos) << bad_preset.err;
  EXPECT_EQ(run("detect --sample --mouth-open 3 --out " + dir_.string()).exit_code, 2);
  EXPECT_EQ(run("detect --sample --bogus").exit_code, 2);
  const CliResult help = run("detect --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--preset"), std::string::npos);
}

std::string read_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}

cv::Mat face_image() {
  mealassist::io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  return mealassist::io::render_synthetic_face(p).bgr;
}

int count_errors(const std::vector<nlohmann::json>& recs) {
  int n = 0;
  for (const auto& j : recs) n += j.contains("error");
  return n;
}

TEST_F(DetectCli, TruncatedJpegAndPngAreRefusedByNameAndTheGoodFileIsStillDetected) {
  const cv::Mat face = face_image();
  const fs::path good = dir_ / "good.jpg", cut_jpg = dir_ / "cut.jpg", cut_png = dir_ / "cut.png";
  ASSERT_TRUE(cv::imwrite(good.string(), face));
  const std::string jpg = read_bytes(good);
  write_bytes(cut_jpg, jpg.substr(0, jpg.size() / 2));
  std::vector<std::uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", face, png));
  write_bytes(cut_png, std::string(png.begin(), png.begin() + static_cast<long>(png.size() / 2)));
  const fs::path out = dir_ / "out";
  const CliResult r = run("detect " + cut_jpg.string() + " " + good.string() + " " +
                          cut_png.string() + " --json --out " + out.string());
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_NE(r.err.find("'" + cut_jpg.string() + "': truncated JPEG"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("'" + cut_png.string() + "': truncated PNG"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("Premature end"), std::string::npos) << r.err;  // never decoded
  EXPECT_EQ(r.err.find(good.string()), std::string::npos) << r.err;
  const auto recs = json_lines(r.out);
  ASSERT_EQ(recs.size(), 3u) << r.out;
  EXPECT_TRUE(recs[0].contains("error"));
  EXPECT_EQ(recs[1].value("reason", ""), "ok") << recs[1];
  EXPECT_TRUE(recs[2].contains("error"));
  EXPECT_FALSE(fs::exists(out / "cut_detect.png"));
  EXPECT_TRUE(fs::exists(out / "good_detect.png"));
}

TEST_F(DetectCli, TooSmallImagesNameTheFileAndTheMinimumSizeAndExitOne) {
  // Block side max(4, round(16 * width / 640)) px for both presets; 3 x 3 blocks needed.
  struct Case {
    const char* name;
    int w, h;
    const char* minimum;
  };
  const Case cases[] = {{"one.png", 1, 1, "at least 12 x 12 px"},
                        {"two.png", 2, 2, "at least 12 x 12 px"},
                        {"eleven.png", 11, 11, "at least 12 x 12 px"},
                        {"strip.png", 5000, 10, "at least 375 x 375 px"}};
  std::string files;
  for (const Case& c : cases) {
    cv::Mat m(c.h, c.w, CV_8UC3, cv::Scalar(40, 80, 160));
    ASSERT_TRUE(cv::imwrite((dir_ / c.name).string(), m));
    files += (dir_ / c.name).string() + " ";
  }
  ASSERT_TRUE(cv::imwrite((dir_ / "good.png").string(), face_image()));
  const fs::path out = dir_ / "out";
  for (const char* preset : {"default", "thesis"}) {
    const CliResult r = run("detect " + files + (dir_ / "good.png").string() + " --json --preset " +
                            preset + " --out " + out.string());
    ASSERT_TRUE(r.exited()) << r.describe();
    EXPECT_EQ(r.exit_code, 1) << r.describe();
    for (const Case& c : cases) {
      const std::string line_start = "image '" + (dir_ / c.name).string() + "' (" +
                                     std::to_string(c.w) + " x " + std::to_string(c.h) + " px)";
      const auto at = r.err.find(line_start);
      ASSERT_NE(at, std::string::npos) << r.err;
      const std::string line = r.err.substr(at, r.err.find('\n', at) - at);
      EXPECT_NE(line.find("too small"), std::string::npos) << line;
      EXPECT_NE(line.find(c.minimum), std::string::npos) << line;
      EXPECT_FALSE(fs::exists(out / (fs::path(c.name).stem().string() + "_detect.png")));
    }
    const auto recs = json_lines(r.out);
    ASSERT_EQ(recs.size(), 5u) << r.out;
    EXPECT_EQ(count_errors(recs), 4) << r.out;
    EXPECT_EQ(recs[0]["reason"], "bad_input");
    EXPECT_EQ(recs[0]["min_px"], 12);
    EXPECT_EQ(recs[3]["min_px"], 375);
    EXPECT_NE(recs[3]["error"].get<std::string>().find("strip.png"), std::string::npos);
    EXPECT_EQ(recs[4].value("reason", ""), "ok") << recs[4];
  }
}

TEST_F(DetectCli, TheSmallestAcceptedImageIsTwelveByTwelve) {
  const fs::path f = dir_ / "twelve.png";
  ASSERT_TRUE(cv::imwrite(f.string(), cv::Mat(12, 12, CV_8UC3, cv::Scalar(40, 80, 160))));
  const CliResult r = run("detect " + f.string() + " --json --out " + (dir_ / "o").string());
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 0) << r.describe();
  const auto recs = json_lines(r.out);
  ASSERT_EQ(recs.size(), 1u) << r.out;
  EXPECT_FALSE(recs[0].contains("error")) << recs[0];
  EXPECT_NE(recs[0]["reason"], "bad_input") << recs[0];
}

TEST_F(DetectCli, NonImagesAreNamedWithTheReasonAndExitOne) {
  const fs::path empty = dir_ / "empty.jpg", text = dir_ / "notes.png", folder = dir_ / "folder";
  std::ofstream(empty).close();
  write_bytes(text, "shopping list: rice, miso, tofu\n");
  fs::create_directories(folder);
  struct Case {
    std::string path, fragment;
  };
  const Case cases[] = {{"/etc/passwd", "not an image format"},
                        {folder.string(), "is a directory"},
                        {empty.string(), "the file is empty"},
                        {text.string(), "not an image format"}};
  for (const Case& c : cases) {
    const CliResult r = run("detect " + c.path + " --out " + (dir_ / "o").string());
    ASSERT_TRUE(r.exited()) << r.describe();
    EXPECT_EQ(r.exit_code, 1) << r.describe();
    EXPECT_NE(r.err.find("'" + c.path + "'"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.fragment), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
  const CliResult bogus =
      run("detect " + text.string() + " --preset bogus --out " + (dir_ / "o").string());
  ASSERT_TRUE(bogus.exited()) << bogus.describe();
  EXPECT_EQ(bogus.exit_code, 2) << bogus.describe();
  EXPECT_NE(bogus.err.find("'bogus'"), std::string::npos) << bogus.err;
}

TEST_F(DetectCli, AMissingOrBrokenModelFileExitsOneNamingIt) {
  const fs::path missing = dir_ / "no_such_model.bin", junk = dir_ / "junk_model.bin";
  write_bytes(junk, "not a face alignment model\n");
  for (const fs::path& m : {missing, junk}) {
    const CliResult r =
        run("detect --sample --model " + m.string() + " --out " + (dir_ / "o").string());
    ASSERT_TRUE(r.exited()) << r.describe();
    EXPECT_EQ(r.exit_code, 1) << r.describe();
    EXPECT_NE(r.err.find(m.string()), std::string::npos) << r.describe();
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
}

TEST_F(DetectCli, TheModelFileGivenIsTheOneUsed) {
  // The built-in model written to a file gives the built-in result; the same model with a
  // face threshold no window can pass finds no face: the file, not the built-in model, ran.
  mealassist::vision::AlignModel m = mealassist::vision::AlignModel::builtin();
  const auto same = m.serialize();
  m.face_threshold = 1e9;
  const auto strict = m.serialize();
  const fs::path same_file = dir_ / "same.bin", strict_file = dir_ / "strict.bin";
  std::ofstream(same_file, std::ios::binary)
      .write(reinterpret_cast<const char*>(same.data()), static_cast<std::streamsize>(same.size()));
  std::ofstream(strict_file, std::ios::binary)
      .write(reinterpret_cast<const char*>(strict.data()),
             static_cast<std::streamsize>(strict.size()));
  const CliResult a = run("detect --sample --json --model " + same_file.string() + " --out " +
                          (dir_ / "a").string());
  ASSERT_EQ(a.exit_code, 0) << a.describe();
  const auto ja = json_lines(a.out);
  ASSERT_EQ(ja.size(), 1u);
  EXPECT_EQ(ja[0]["reason"], "ok") << ja[0].dump();
  const CliResult b = run("detect --sample --json --model " + strict_file.string() + " --out " +
                          (dir_ / "b").string());
  ASSERT_TRUE(b.exited()) << b.describe();
  const auto jb = json_lines(b.out);
  ASSERT_EQ(jb.size(), 1u) << b.describe();
  EXPECT_EQ(jb[0]["reason"], "no_face") << jb[0].dump();
}

TEST_F(DetectCli, AModelWithTheThesisPresetIsAUsageError) {
  const auto r =
      run("detect --sample --preset thesis --model whatever.bin --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, 2) << r.all;
  EXPECT_NE(r.err.find("--model"), std::string::npos) << r.err;
}
// An 85 kB JPEG whose header says 20000 x 20000 (400 megapixels) made detect use 5.2 GB.
fs::path write_bomb(const fs::path& dir) {
  auto jpg = mealassist::test::encode_image(".jpg", mealassist::test::noise_image(300, 200),
                                            {cv::IMWRITE_JPEG_QUALITY, 95});
  mealassist::test::set_jpeg_size(jpg, 20000, 20000);
  const fs::path p = dir / "bomb.jpg";
  mealassist::test::write_image_bytes(p.string(), jpg);
  return p;
}

fs::path write_face(const fs::path& dir) {
  const fs::path p = dir / "face.png";
  EXPECT_TRUE(cv::imwrite(p.string(), mealassist::io::render_synthetic_face({}).bgr));
  return p;
}

TEST_F(DetectCli, AnImageOverThePixelLimitIsRefusedFromItsHeaderAndTheNextIsDetected) {
  const fs::path bomb = write_bomb(dir_), face = write_face(dir_);
  const CliResult r =
      run("detect " + bomb.string() + " " + face.string() + " --out " + (dir_ / "o").string());
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_NE(r.err.find("'" + bomb.string() +
                       "': it is 20000 x 20000 px (400.0 megapixels), more than the limit of "
                       "40.0 megapixels (set MEALASSIST_MAX_IMAGE_PIXELS"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.out.find(face.string() + ": mouth_closed  face "), std::string::npos) << r.out;
  // The limit is the environment's when set.
  ::setenv("MEALASSIST_MAX_IMAGE_PIXELS", "1000", 1);
  const CliResult small = run("detect " + face.string() + " --out " + (dir_ / "o").string());
  ::unsetenv("MEALASSIST_MAX_IMAGE_PIXELS");
  EXPECT_EQ(small.exit_code, 1) << small.describe();
  EXPECT_NE(small.err.find("more than the limit of 0.0 megapixels"), std::string::npos)
      << small.err;
}

TEST_F(DetectCli, AnImageThatRunsOutOfMemoryIsNamedAndTheBatchGoesOn) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer reserves more address space than the limit this test sets";
#endif
  const fs::path bomb = write_bomb(dir_), face = write_face(dir_);
  // The pixel limit raised past the bomb, and 2 GB of address space for the command: decoding
  // (1.2 GB) succeeds and detecting on it does not.
  ::setenv("MEALASSIST_MAX_IMAGE_PIXELS", "1000000000", 1);
  rlimit before{};
  ASSERT_EQ(::getrlimit(RLIMIT_AS, &before), 0);
  rlimit limited = before;
  limited.rlim_cur = std::min<rlim_t>(before.rlim_max, rlim_t{2} << 30);
  ASSERT_EQ(::setrlimit(RLIMIT_AS, &limited), 0);
  const CliResult r = run("detect " + bomb.string() + " " + face.string() + " --json --out " +
                          (dir_ / "o").string());
  ASSERT_EQ(::setrlimit(RLIMIT_AS, &before), 0);
  ::unsetenv("MEALASSIST_MAX_IMAGE_PIXELS");
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_NE(r.err.find("'" + bomb.string() + "'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("not enough memory"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("bad_alloc"), std::string::npos) << r.err;
  const auto recs = json_lines(r.out);
  ASSERT_EQ(recs.size(), 2u) << r.out;
  EXPECT_EQ(recs[0].value("file", ""), bomb.string());
  EXPECT_TRUE(recs[0].contains("error"));
  EXPECT_EQ(recs[1].value("file", ""), face.string());
  EXPECT_FALSE(recs[1].contains("error")) << recs[1].dump();
  EXPECT_TRUE(recs[1]["face"]["found"].get<bool>()) << recs[1].dump();
}

TEST_F(DetectCli, AModelThatIsDevZeroOrAFifoIsRefusedNotReadForever) {
  const fs::path fifo = dir_ / "model.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  for (const std::string& m : {std::string("/dev/zero"), fifo.string()}) {
    const CliResult r = mealassist::test::run_cli(
        "detect --sample --model " + m + " --out " + (dir_ / "o").string(),
        std::chrono::seconds(20));
    ASSERT_TRUE(r.exited()) << r.describe();
    EXPECT_EQ(r.exit_code, 1) << r.describe();
    EXPECT_NE(r.err.find("model '" + m + "': is not a regular file"), std::string::npos) << r.err;
  }
}

}  // namespace
