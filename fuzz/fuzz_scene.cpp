// The scene script parser (io/scene.hpp, parse_scene_script) and pose interpolation.
#include <cstddef>
#include <cstdint>

#include "fuzz_common.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/io/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t n) {
  using namespace mealassist;
  try {
    const io::SceneScript s = io::parse_scene_script(fuzz::text_of(data, n), "fuzz.scene");
    for (int i = 0; i <= 16; ++i) (void)s.pose_at(s.duration_s * i / 16.0);
    for (const auto& e : s.events) (void)io::to_string(e.kind);
  } catch (const Error&) {
  }
  return 0;
}
