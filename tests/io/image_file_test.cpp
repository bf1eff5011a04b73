// Loading images: colour files load as BGR; unreadable, empty, truncated, corrupt and grayscale
// files are named.
#include "mealassist/io/image_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "common/image_bytes.hpp"
#include "mealassist/common/error.hpp"

namespace {

namespace fs = std::filesystem;
using namespace mealassist;

class ImageFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mealassist_image_file_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const char* name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

void expect_io_error(const std::string& path, const char* fragment) {
  try {
    io::load_color_image(path);
    ADD_FAILURE() << path << " loaded";
  } catch (const IoError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
  }
}

TEST_F(ImageFile, ColourPngLoadsAsTheSameBgrPixels) {
  cv::Mat img(30, 40, CV_8UC3);
  cv::randu(img, 0, 255);
  ASSERT_TRUE(cv::imwrite(path("c.png"), img));
  const cv::Mat back = io::load_color_image(path("c.png"));
  ASSERT_EQ(back.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(img, back, cv::NORM_INF), 0.0);
}

TEST_F(ImageFile, FourChannelPngDropsAlpha) {
  cv::Mat img(10, 10, CV_8UC4, cv::Scalar(10, 20, 30, 128));
  ASSERT_TRUE(cv::imwrite(path("a.png"), img));
  const cv::Mat back = io::load_color_image(path("a.png"));
  EXPECT_EQ(back.type(), CV_8UC3);
  EXPECT_EQ(back.at<cv::Vec3b>(0, 0), cv::Vec3b(10, 20, 30));
}

TEST_F(ImageFile, MissingEmptyJunkAndDirectoryAreNamedErrors) {
  expect_io_error(path("missing.png"), "no such file");
  std::ofstream(path("empty.png")).close();
  expect_io_error(path("empty.png"), "empty");
  std::ofstream(path("junk.jpg")) << "definitely not a jpeg";
  expect_io_error(path("junk.jpg"), "unreadable");
  expect_io_error(dir_.string(), "directory");
}

TEST_F(ImageFile, GrayscaleFilesAreRefusedEvenWhenStoredAsColour) {
  cv::Mat g(20, 20, CV_8UC1);
  cv::randu(g, 0, 255);
  ASSERT_TRUE(cv::imwrite(path("g.png"), g));
  expect_io_error(path("g.png"), "grayscale");
  cv::Mat g3;
  cv::cvtColor(g, g3, cv::COLOR_GRAY2BGR);
  ASSERT_TRUE(cv::imwrite(path("g3.png"), g3));
  expect_io_error(path("g3.png"), "grayscale");
}

TEST_F(ImageFile, SixteenBitImagesAreRefused) {
  cv::Mat img(10, 10, CV_16UC3, cv::Scalar(1000, 2000, 3000));
  ASSERT_TRUE(cv::imwrite(path("d.png"), img));
  expect_io_error(path("d.png"), "8 bits");
}

std::vector<std::uint8_t> encode(const char* ext, const cv::Mat& img,
                                 const std::vector<int>& params = {}) {
  std::vector<std::uint8_t> buf;
  EXPECT_TRUE(cv::imencode(ext, img, buf, params));
  return buf;
}

void write(const std::string& path, const std::vector<std::uint8_t>& bytes, std::size_t n) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(n));
}

cv::Mat colour_noise(int w, int h) {
  cv::Mat img(h, w, CV_8UC3);
  cv::randu(img, 0, 255);
  cv::GaussianBlur(img, img, {5, 5}, 0);  // compressible, like a photo
  return img;
}

TEST_F(ImageFile, TruncatedJpegIsRefusedAsTruncatedAtEveryCutPoint) {
  const auto jpg = encode(".jpg", colour_noise(160, 120));
  write(path("whole.jpg"), jpg, jpg.size());
  EXPECT_EQ(io::load_color_image(path("whole.jpg")).cols, 160);
  // Just the EOI marker missing, half the scan, only the headers, and seeded random cuts.
  std::vector<std::size_t> cuts = {jpg.size() - 2, jpg.size() - 1, jpg.size() / 2, 200, 4};
  cv::RNG rng(20261213);
  for (int i = 0; i < 40; ++i)
    cuts.push_back(static_cast<std::size_t>(rng.uniform(3, static_cast<int>(jpg.size()) - 1)));
  for (std::size_t cut : cuts) {
    SCOPED_TRACE("cut at " + std::to_string(cut) + " of " + std::to_string(jpg.size()));
    write(path("cut.jpg"), jpg, cut);
    expect_io_error(path("cut.jpg"), "truncated JPEG");
  }
}

TEST_F(ImageFile, TruncatedPngIsRefusedAsTruncatedAtEveryCutPoint) {
  const auto png = encode(".png", colour_noise(160, 120));
  std::vector<std::size_t> cuts = {png.size() - 1, png.size() - 12, png.size() / 2, 20, 9};
  cv::RNG rng(7);
  for (int i = 0; i < 40; ++i)
    cuts.push_back(static_cast<std::size_t>(rng.uniform(8, static_cast<int>(png.size()) - 1)));
  for (std::size_t cut : cuts) {
    SCOPED_TRACE("cut at " + std::to_string(cut) + " of " + std::to_string(png.size()));
    write(path("cut.png"), png, cut);
    expect_io_error(path("cut.png"), "truncated PNG");
  }
}

TEST_F(ImageFile, ProgressiveJpegAndBytesAfterTheEndMarkerStillLoad) {
  const cv::Mat img = colour_noise(64, 48);
  auto prog = encode(".jpg", img, {cv::IMWRITE_JPEG_PROGRESSIVE, 1});  // several scans
  write(path("prog.jpg"), prog, prog.size());
  EXPECT_EQ(io::load_color_image(path("prog.jpg")).rows, 48);
  auto jpg = encode(".jpg", img, {cv::IMWRITE_JPEG_RST_INTERVAL, 2});  // RST markers
  write(path("rst.jpg"), jpg, jpg.size());
  EXPECT_EQ(io::load_color_image(path("rst.jpg")).rows, 48);
  for (int b : {0x00, 0xFF, 0xD9, 0x42})
    jpg.push_back(static_cast<std::uint8_t>(b));  // camera trailer
  write(path("trailer.jpg"), jpg, jpg.size());
  EXPECT_EQ(io::load_color_image(path("trailer.jpg")).rows, 48);
}

TEST_F(ImageFile, RealSampleJpegsPassTheStructureCheck) {
  const fs::path dir = MEALASSIST_OPENCV_SAMPLES;
  if (!fs::is_directory(dir)) GTEST_SKIP() << "no OpenCV samples at " << dir;
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext != ".jpg" && ext != ".png") continue;
    std::ifstream f(e.path(), std::ios::binary);
    const std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(f)),
                                      std::istreambuf_iterator<char>());
    const std::string problem = ext == ".jpg" ? io::jpeg_structure_problem(b.data(), b.size())
                                              : io::png_structure_problem(b.data(), b.size());
    EXPECT_EQ(problem, "") << e.path();
    ++n;
  }
  EXPECT_GT(n, 10);
}

TEST_F(ImageFile, CorruptJpegAndPngHeadersAreNamedCorrupt) {
  auto jpg = encode(".jpg", colour_noise(32, 32));
  ASSERT_EQ(jpg[2], 0xFF);  // the first segment (APP0)
  jpg[4] = 0x00;
  jpg[5] = 0x01;  // its length: 1 < 2, impossible
  write(path("bad.jpg"), jpg, jpg.size());
  expect_io_error(path("bad.jpg"), "corrupt JPEG");
  auto png = encode(".png", colour_noise(32, 32));
  png[12] = '1';  // IHDR -> 1HDR
  write(path("bad.png"), png, png.size());
  expect_io_error(path("bad.png"), "corrupt PNG");
}

TEST_F(ImageFile, TextFileNamedPngAndASpecialFileAreNamedErrors) {
  std::ofstream(path("notes.png")) << "shopping list: rice, miso\n";
  expect_io_error(path("notes.png"), "not an image format");
  expect_io_error("/dev/null", "not a regular file");
}

TEST_F(ImageFile, RandomlyDamagedFilesEitherLoadOrThrowIoErrorNeverCrash) {
  // Seeded byte flips (libjpeg may print "Corrupt JPEG data" warnings for some of them: damaged
  // entropy-coded data is beyond the structure check).
  cv::RNG rng(42);
  for (const char* ext : {".jpg", ".png"}) {
    const auto good = encode(ext, colour_noise(48, 40));
    int loaded = 0, refused = 0;
    for (int trial = 0; trial < 150; ++trial) {
      auto bytes = good;
      const int flips = rng.uniform(1, 9);
      for (int k = 0; k < flips; ++k)
        bytes[static_cast<std::size_t>(rng.uniform(2, static_cast<int>(bytes.size())))] =
            static_cast<std::uint8_t>(rng.uniform(0, 256));
      const std::string f = path(ext[1] == 'j' ? "d.jpg" : "d.png");
      write(f, bytes, bytes.size());
      try {
        const cv::Mat m = io::load_color_image(f);
        EXPECT_EQ(m.type(), CV_8UC3);
        ++loaded;
      } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
        ++refused;
      }
    }
    EXPECT_EQ(loaded + refused, 150) << ext;
    EXPECT_GT(refused, 0) << ext;  // the checks do fire on damaged files
  }
}

TEST_F(ImageFile, AFifoIsRefusedWithoutBlockingByEveryLoader) {
  const std::string fifo = path("fifo.png");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  expect_io_error(fifo, "not a regular file");
  EXPECT_THROW(io::load_image(fifo), IoError);
  EXPECT_THROW(io::load_image_gray(fifo), IoError);
  std::string why;
  EXPECT_TRUE(io::try_load_image_bgr(fifo, why).empty());
  EXPECT_NE(why.find("not a regular file"), std::string::npos) << why;
}

TEST_F(ImageFile, DeclaredSizeIsReadFromPngJpegBmpAndPnmHeaders) {
  const cv::Mat img = colour_noise(37, 23);
  for (const char* ext : {".png", ".jpg", ".bmp", ".ppm"}) {
    const auto b = encode(ext, img);
    const io::DeclaredSize d = io::declared_size(b.data(), b.size());
    EXPECT_EQ(d.width, 37u) << ext;
    EXPECT_EQ(d.height, 23u) << ext;
  }
  const std::uint8_t text[] = "hello";
  EXPECT_EQ(io::declared_size(text, sizeof text).width, 0u);
}

TEST_F(ImageFile, AHeaderDeclaringTooManyPixelsIsRefusedBeforeDecodingInWords) {
  // An 85 kB JPEG whose header says 20000 x 20000 (400 megapixels; decoding it took 5.2 GB).
  auto jpg =
      test::encode_image(".jpg", test::noise_image(200, 150), {cv::IMWRITE_JPEG_QUALITY, 95});
  test::set_jpeg_size(jpg, 20000, 20000);
  write(path("bomb.jpg"), jpg, jpg.size());
  expect_io_error(path("bomb.jpg"),
                  "20000 x 20000 px (400.0 megapixels), more than the limit of 40.0 megapixels");
  expect_io_error(path("bomb.jpg"), "MEALASSIST_MAX_IMAGE_PIXELS");
  // A PNG declaring 100000 x 100000 gave OpenCV's raw assertion text.
  auto png = test::encode_image(".png", test::noise_image(16, 16));
  test::set_png_size(png, 100000, 100000);
  write(path("bomb.png"), png, png.size());
  try {
    io::load_image(path("bomb.png"));
    ADD_FAILURE() << "loaded";
  } catch (const IoError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("megapixels"), std::string::npos) << msg;
    EXPECT_EQ(msg.find("Assertion"), std::string::npos) << msg;
  }
}

TEST_F(ImageFile, ThePixelLimitCanBeChanged) {
  const auto png = encode(".png", colour_noise(100, 100));
  write(path("p.png"), png, png.size());
  const std::uint64_t before = io::max_image_pixels();
  EXPECT_EQ(before, 40'000'000u);
  io::set_max_image_pixels(9999);
  expect_io_error(path("p.png"), "100 x 100 px");
  io::set_max_image_pixels(10000);
  EXPECT_EQ(io::load_color_image(path("p.png")).cols, 100);
  io::set_max_image_pixels(before);
}

TEST_F(ImageFile, AnIntactJpegWithAStrayFfByteInItsScanDataIsNotCalledTruncated) {
  auto jpg = encode(".jpg", colour_noise(160, 120));
  // An FF inserted into the last part of the scan data, before a byte that is no marker.
  std::size_t at = jpg.size() - 200;
  while (jpg[at] == 0x00 || jpg[at] >= 0xC0 || jpg[at - 1] == 0xFF) ++at;
  jpg.insert(jpg.begin() + static_cast<std::ptrdiff_t>(at), std::uint8_t{0xFF});
  write(path("stray.jpg"), jpg, jpg.size());
  EXPECT_EQ(io::jpeg_structure_problem(jpg.data(), jpg.size()), "");
  EXPECT_EQ(io::load_color_image(path("stray.jpg")).cols,
            160);  // libjpeg decodes it (with a warning)
}

TEST(ViewOf, PointsAtTheMatWithItsStrideAndBgrOrder) {
  cv::Mat big(50, 60, CV_8UC3, cv::Scalar(1, 2, 3));
  const cv::Mat roi = big(cv::Rect(5, 6, 20, 10));
  const vision::RgbView v = io::view_of(roi);
  EXPECT_EQ(v.width, 20);
  EXPECT_EQ(v.height, 10);
  EXPECT_EQ(v.stride, 180u);
  EXPECT_EQ(v.data, roi.data);
  EXPECT_EQ(v.order, vision::ChannelOrder::bgr);
  EXPECT_TRUE(v.valid());
  EXPECT_THROW(io::view_of(cv::Mat(5, 5, CV_8UC1)), IoError);
  EXPECT_THROW(io::view_of(cv::Mat()), IoError);
}

}  // namespace
