#include "maploc/vo/plot.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "maploc/common/error.hpp"

namespace maploc::vo {

void PlotTrajectories(const std::string& png_path, const Trajectory& est, const Trajectory& gt,
                      const std::string& caption) {
  // Ground plane of the KITTI camera: x right, z forward; drawn with z up the image.
  double min_x = -1, max_x = 1, min_z = -1, max_z = 1;
  for (const auto* t : {&est, &gt})
    for (const auto& T : *t) {
      min_x = std::min(min_x, T.translation().x());
      max_x = std::max(max_x, T.translation().x());
      min_z = std::min(min_z, T.translation().z());
      max_z = std::max(max_z, T.translation().z());
    }
  const int size = 800, margin = 60;
  const double span = std::max(max_x - min_x, max_z - min_z) * 1.1 + 1e-9;
  const double scale = (size - 2 * margin) / span;
  const double mid_x = 0.5 * (min_x + max_x), mid_z = 0.5 * (min_z + max_z);
  auto px = [&](const Eigen::Vector3d& p) {
    return cv::Point(static_cast<int>(size / 2 + (p.x() - mid_x) * scale),
                     static_cast<int>(size / 2 - (p.z() - mid_z) * scale));
  };
  cv::Mat img(size, size, CV_8UC3, cv::Scalar(255, 255, 255));
  // Grid every 1, 5, 10, 50 or 100 m so there are about 10 lines.
  double step = 1;
  for (double s : {1.0, 5.0, 10.0, 50.0, 100.0, 500.0})
    if (span / s >= 4) step = s;
  for (double g = std::floor((mid_x - span / 2) / step) * step; g <= mid_x + span / 2; g += step) {
    const cv::Point a = px({g, 0, mid_z - span}), b = px({g, 0, mid_z + span});
    cv::line(img, a, b, cv::Scalar(225, 225, 225), 1);
  }
  for (double g = std::floor((mid_z - span / 2) / step) * step; g <= mid_z + span / 2; g += step) {
    const cv::Point a = px({mid_x - span, 0, g}), b = px({mid_x + span, 0, g});
    cv::line(img, a, b, cv::Scalar(225, 225, 225), 1);
  }
  auto draw = [&](const Trajectory& t, const cv::Scalar& color) {
    for (size_t i = 1; i < t.size(); ++i) cv::line(img, px(t[i - 1].translation()), px(t[i].translation()), color, 2, cv::LINE_AA);
    if (!t.empty()) cv::circle(img, px(t.back().translation()), 5, color, -1, cv::LINE_AA);
  };
  draw(gt, cv::Scalar(0, 160, 0));
  draw(est, cv::Scalar(0, 0, 220));
  cv::putText(img, caption, {10, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, fmt::format("red: VO   green: ground truth   grid {} m   (x right, z forward)", step), {10, size - 15},
              cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  if (!cv::imwrite(png_path, img)) throw Error(fmt::format("{}: cannot write the trajectory plot", png_path));
}

}  // namespace maploc::vo
