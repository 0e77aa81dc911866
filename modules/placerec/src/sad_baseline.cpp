#include "maploc/placerec/sad_baseline.hpp"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "maploc/common/error.hpp"

namespace maploc::placerec {

bool PatchSadParams::Validate(std::string* error) const {
  if (width < 1 || height < 1 || patch < 1 || patch > width || patch > height) {
    if (error) *error = "patch SAD: width, height >= patch >= 1 expected";
    return false;
  }
  return true;
}

std::vector<float> PatchSadDescriptor(const cv::Mat& image, const PatchSadParams& p) {
  std::string err;
  if (!p.Validate(&err)) throw Error(err);
  if (image.empty() || image.depth() != CV_8U) throw Error("patch SAD: expected a non-empty 8-bit image");
  cv::Mat gray = image, small;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  cv::resize(gray, small, cv::Size(p.width, p.height), 0, 0, cv::INTER_AREA);
  cv::Mat f;
  small.convertTo(f, CV_32F);
  // Non-overlapping patches; the last row/column of patches is clipped to the image.
  for (int r0 = 0; r0 < p.height; r0 += p.patch)
    for (int c0 = 0; c0 < p.width; c0 += p.patch) {
      cv::Mat patch = f(cv::Rect(c0, r0, std::min(p.patch, p.width - c0), std::min(p.patch, p.height - r0)));
      cv::Scalar mean, sd;
      cv::meanStdDev(patch, mean, sd);
      patch -= mean[0];
      if (sd[0] > 1e-6) patch /= sd[0];  // flat patch: zero after centring
    }
  return std::vector<float>(f.begin<float>(), f.end<float>());
}

double PatchSadDistance(const std::vector<float>& a, const std::vector<float>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += std::fabs(a[i] - b[i]);
  return a.empty() ? 0.0 : s / static_cast<double>(a.size());
}

}  // namespace maploc::placerec
