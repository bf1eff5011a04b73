// dlib baseline: HOG frontal face detector (no upsampling, so faces smaller than ~80x80 px
// are missed, as with dlib's defaults) + shape_predictor_68_face_landmarks. dlib is
// single-threaded here. The cv::Mat is wrapped, not copied, by dlib::cv_image.
#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>

#include <opencv2/imgproc.hpp>

#include "mealassist/common/error.hpp"
#include "mealassist/io/checked_file.hpp"
#include "mealassist/peers/peers.hpp"

namespace mealassist::peers {

struct DlibFaceLandmarker::Impl {
  dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
  dlib::shape_predictor predictor;
  cv::Mat bgr;  // contiguous 8UC3 buffer when the input needs converting
};

namespace {

cv::Rect to_cv(const dlib::rectangle& r) {
  return {static_cast<int>(r.left()), static_cast<int>(r.top()), static_cast<int>(r.width()),
          static_cast<int>(r.height())};
}

const cv::Mat& as_bgr(const cv::Mat& in, cv::Mat& buffer) {
  if (in.type() == CV_8UC3) return in;
  if (in.type() == CV_8UC1) {
    cv::cvtColor(in, buffer, cv::COLOR_GRAY2BGR);
    return buffer;
  }
  throw IoError("DlibFaceLandmarker: expected an 8-bit BGR or gray image");
}

}  // namespace

DlibFaceLandmarker::DlibFaceLandmarker(const std::string& shape_model_path)
    : impl_(std::make_unique<Impl>()) {
  // Only a regular file of bounded size: a FIFO or /dev/zero would be read forever.
  if (const std::string p = io::regular_file_problem(shape_model_path, io::kMaxPeerModelFileBytes);
      !p.empty())
    throw IoError("cannot load the dlib shape model '" + shape_model_path + "': " + p);
  try {
    dlib::deserialize(shape_model_path) >> impl_->predictor;
  } catch (const std::exception& e) {
    throw IoError("cannot load the dlib shape model '" + shape_model_path + "': " + e.what() +
                  " (Debian package libdlib-data ships shape_predictor_68_face_landmarks.dat)");
  }
  if (impl_->predictor.num_parts() != 68)
    throw IoError("dlib shape model '" + shape_model_path + "' has " +
                  std::to_string(impl_->predictor.num_parts()) + " parts, expected 68");
}

DlibFaceLandmarker::~DlibFaceLandmarker() = default;
DlibFaceLandmarker::DlibFaceLandmarker(DlibFaceLandmarker&&) noexcept = default;
DlibFaceLandmarker& DlibFaceLandmarker::operator=(DlibFaceLandmarker&&) noexcept = default;

std::vector<cv::Rect> DlibFaceLandmarker::detect_boxes(const cv::Mat& bgr) {
  std::vector<cv::Rect> boxes;
  if (bgr.empty()) return boxes;
  const cv::Mat& img = as_bgr(bgr, impl_->bgr);
  const dlib::cv_image<dlib::bgr_pixel> view(img);
  for (const auto& r : impl_->detector(view)) boxes.push_back(to_cv(r));
  return boxes;
}

std::vector<DlibFace> DlibFaceLandmarker::detect(const cv::Mat& bgr) {
  std::vector<DlibFace> faces;
  if (bgr.empty()) return faces;
  const cv::Mat& img = as_bgr(bgr, impl_->bgr);
  const dlib::cv_image<dlib::bgr_pixel> view(img);
  for (const auto& r : impl_->detector(view)) {
    const dlib::full_object_detection shape = impl_->predictor(view, r);
    DlibFace face;
    face.box = to_cv(r);
    for (unsigned long i = 0; i < 68; ++i) {
      const dlib::point p = shape.part(i);
      face.landmarks[i] = cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y()));
    }
    faces.push_back(face);
  }
  return faces;
}

}  // namespace mealassist::peers
