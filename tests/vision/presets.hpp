// Detector configurations the vision tests pin explicitly.
#pragma once

#include "mealassist/vision/detector.hpp"

namespace mealassist::test {

/// The default preset's skin / dark-blob pipeline: the thesis's steps 1-9 with the default
/// preset's robustness numbers, but without the learned alignment that
/// DetectorConfig::defaults() uses for steps 5-8 since commit 28cb612 ("vision: learned face
/// alignment"). Tests of that pipeline's internals (dark-blob nostril candidates, row profile,
/// mouth search rectangle and dark mouth area, eye blobs, sub-pixel nostril centroids on the
/// drawn face) pin it; the default preset itself (learned alignment) is tested in
/// vision/align_tests.cpp.
inline vision::DetectorConfig blob_defaults() {
  vision::DetectorConfig c = vision::DetectorConfig::defaults();
  c.learned_alignment = false;
  return c;
}

}  // namespace mealassist::test
