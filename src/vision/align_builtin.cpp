// The face alignment model built into the program: models/face_align.bin (written by
// `mealassist train`), linked in as read-only bytes with the assembler's .incbin.
#include <cstddef>
#include <span>

#include "mealassist/common/error.hpp"
#include "mealassist/vision/align.hpp"

#ifdef MEALASSIST_ALIGN_MODEL
__asm__(
    ".section .rodata\n"
    ".balign 16\n"
    ".global mealassist_align_model_begin\n"
    "mealassist_align_model_begin:\n"
    ".incbin \"" MEALASSIST_ALIGN_MODEL
    "\"\n"
    ".global mealassist_align_model_end\n"
    "mealassist_align_model_end:\n"
    ".previous\n");
extern "C" const std::byte mealassist_align_model_begin[];
extern "C" const std::byte mealassist_align_model_end[];
#endif

namespace mealassist::vision {

const AlignModel& AlignModel::builtin() {
#ifdef MEALASSIST_ALIGN_MODEL
  // The tree leaves and the linear maps' weights are read in place from these static bytes,
  // not copied (about 7 MB less private memory).
  static const AlignModel model = parse_static(std::span<const std::byte>(
      mealassist_align_model_begin,
      static_cast<std::size_t>(mealassist_align_model_end - mealassist_align_model_begin)));
  return model;
#else
  throw ConfigError(
      "face alignment model: this build has none (src/vision/models/face_align.bin was missing "
      "at configure time; run `mealassist train` and rebuild)");
#endif
}

}  // namespace mealassist::vision
