#pragma once
// Patch-normalised SAD baseline (Milford, "Vision-based place recognition: how low can you go?",
// IJRR 2013; the SAD descriptor of stschubert/VPR_Tutorial): grey, area-downsampled to a tiny
// image, each patch normalised to zero mean and unit variance, mean absolute difference.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "maploc/common/params.hpp"

namespace maploc::placerec {

struct PatchSadParams {
  int width = 64;   // downsampled image width [px] (~3k pixels, the tutorial's ~2k scale)
  int height = 48;  // [px]
  int patch = 8;    // patch side of the normalisation [px]
  bool Validate(std::string* error) const;

  template <typename A>
  void Serialize(A* a) {
    a->Visit("width", &width, "px", "downsampled image width", params::AtLeast(1));
    a->Visit("height", &height, "px", "downsampled image height", params::AtLeast(1));
    a->Visit("patch", &patch, "px", "patch side of the normalisation", params::AtLeast(1));
  }
};

/// Throws maploc::Error on an empty or non-8-bit image.
std::vector<float> PatchSadDescriptor(const cv::Mat& image, const PatchSadParams& params = PatchSadParams());
/// Mean absolute difference (lower = more similar).
double PatchSadDistance(const std::vector<float>& a, const std::vector<float>& b);

}  // namespace maploc::placerec
