// OpenCV Haar cascade baseline. Threading is the caller's choice: OpenCV parallelises
// detectMultiScale over its own thread pool; benchmarks and `mealassist evaluate` call
// cv::setNumThreads(1) first so the figures compare single-threaded work.
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include "mealassist/common/error.hpp"
#include "mealassist/io/checked_file.hpp"
#include "mealassist/peers/peers.hpp"

namespace mealassist::peers {

struct HaarFaceDetector::Impl {
  cv::CascadeClassifier cascade;
  cv::Mat gray;  // reused buffer
};

HaarFaceDetector::HaarFaceDetector(const std::string& cascade_path)
    : impl_(std::make_unique<Impl>()) {
  // Only a regular file of bounded size (cv::FileStorage would block on a FIFO), whose XML
  // nesting OpenCV's recursive parser survives.
  const std::string where = "cannot load the Haar cascade '" + cascade_path + "': ";
  const std::string text =
      io::read_regular_text(cascade_path, "Haar cascade", io::kMaxPeerModelFileBytes);
  if (const std::string p = io::markup_nesting_problem(text); !p.empty()) throw IoError(where + p);
  bool ok = false;
  try {
    ok = impl_->cascade.load(cascade_path);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok || impl_->cascade.empty())
    throw IoError("cannot load the Haar cascade '" + cascade_path +
                  "' (Debian package opencv-data ships it under /usr/share/opencv4/haarcascades)");
}

HaarFaceDetector::~HaarFaceDetector() = default;
HaarFaceDetector::HaarFaceDetector(HaarFaceDetector&&) noexcept = default;
HaarFaceDetector& HaarFaceDetector::operator=(HaarFaceDetector&&) noexcept = default;

std::vector<cv::Rect> HaarFaceDetector::detect(const cv::Mat& bgr) {
  std::vector<cv::Rect> faces;
  if (bgr.empty()) return faces;
  if (bgr.type() == CV_8UC3)
    cv::cvtColor(bgr, impl_->gray, cv::COLOR_BGR2GRAY);
  else if (bgr.type() == CV_8UC1)
    impl_->gray = bgr;
  else
    throw IoError("HaarFaceDetector: expected an 8-bit BGR or gray image");
  // The settings of OpenCV's face-detection tutorial: scale step 1.1, 3 neighbours, min 60x60.
  impl_->cascade.detectMultiScale(impl_->gray, faces, 1.1, 3, 0, cv::Size(60, 60));
  return faces;
}

}  // namespace mealassist::peers
