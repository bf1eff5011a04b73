// Loading images: colour files load as BGR; unreadable, empty and grayscale files are named.
#include "mealassist/io/image_file.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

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
