// The 300-W .pts reader (eval/dataset.hpp, parse_pts) and what is derived from its points
// (eval/landmarks.hpp).
#include <cstddef>
#include <cstdint>
#include <sstream>

#include "fuzz_common.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/eval/dataset.hpp"
#include "mealassist/eval/landmarks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t n) {
  using namespace mealassist;
  std::istringstream in(fuzz::text_of(data, n));
  try {
    const eval::Landmarks68 p = eval::parse_pts(in, "fuzz.pts");
    const eval::FacePoints fp = eval::derive_points(p);
    (void)eval::landmark_box(p);
    const eval::HeadPose hp = eval::head_pose(p);
    (void)eval::yaw_bin(hp.yaw_index);
    (void)eval::pitch_bin(hp.pitch_index);
    (void)eval::roll_bin(hp.roll_deg);
    eval::FaceSample s;
    s.id = "fuzz";
    s.landmarks = p;
    s.face_box = eval::landmark_box(p);
    (void)eval::face_annotation_problem(s, cv::Size(640, 480));
    (void)fp;
  } catch (const Error&) {
  }
  return 0;
}
