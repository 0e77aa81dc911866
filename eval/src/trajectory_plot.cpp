#include "maploc/eval/trajectory_plot.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "maploc/common/error.hpp"

namespace maploc::vo {
namespace {

double NiceStep(double span) {
  double step = 0.01;
  for (double s : {0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0})
    if (span / s >= 4) step = s;
  return step;
}

// One panel: camera x (right) horizontally, z (forward) up, each axis with its own metres per
// pixel (equal when `equal_aspect`), a grid and both tracks.
void DrawPanel(cv::Mat& img, const cv::Rect& box, const Trajectory& est, const Trajectory& gt, bool equal_aspect,
               const std::string& title) {
  double min_x = 1e18, max_x = -1e18, min_z = 1e18, max_z = -1e18;
  for (const auto* t : {&est, &gt})
    for (const auto& T : *t) {
      min_x = std::min(min_x, T.translation().x());
      max_x = std::max(max_x, T.translation().x());
      min_z = std::min(min_z, T.translation().z());
      max_z = std::max(max_z, T.translation().z());
    }
  if (min_x > max_x) min_x = max_x = min_z = max_z = 0;
  double span_x = std::max(max_x - min_x, 0.2) * 1.15, span_z = std::max(max_z - min_z, 0.2) * 1.15;
  if (equal_aspect) span_x = span_z = std::max(span_x * box.height / box.width, span_z) ;
  const double sx = equal_aspect ? box.height / span_z : box.width / span_x, sz = box.height / span_z;
  if (equal_aspect) span_x = box.width / sx;
  const double mid_x = 0.5 * (min_x + max_x), mid_z = 0.5 * (min_z + max_z);
  auto px = [&](double x, double z) {
    return cv::Point(static_cast<int>(box.x + box.width / 2 + (x - mid_x) * sx),
                     static_cast<int>(box.y + box.height / 2 - (z - mid_z) * sz));
  };
  const double step_x = NiceStep(span_x), step_z = NiceStep(span_z);
  for (double g = std::floor((mid_x - span_x / 2) / step_x) * step_x; g <= mid_x + span_x / 2; g += step_x) {
    if (std::abs(px(g, 0).x - box.x - box.width / 2) > box.width / 2) continue;
    cv::line(img, px(g, mid_z - span_z / 2), px(g, mid_z + span_z / 2), cv::Scalar(225, 225, 225), 1);
  }
  for (double g = std::floor((mid_z - span_z / 2) / step_z) * step_z; g <= mid_z + span_z / 2; g += step_z) {
    if (std::abs(px(0, g).y - box.y - box.height / 2) > box.height / 2) continue;
    cv::line(img, px(mid_x - span_x / 2, g), px(mid_x + span_x / 2, g), cv::Scalar(225, 225, 225), 1);
  }
  auto draw = [&](const Trajectory& t, const cv::Scalar& color) {
    for (size_t i = 1; i < t.size(); ++i)
      cv::line(img, px(t[i - 1].translation().x(), t[i - 1].translation().z()),
               px(t[i].translation().x(), t[i].translation().z()), color, 2, cv::LINE_AA);
    if (!t.empty()) cv::circle(img, px(t.back().translation().x(), t.back().translation().z()), 5, color, -1, cv::LINE_AA);
  };
  draw(gt, cv::Scalar(0, 160, 0));
  draw(est, cv::Scalar(0, 0, 220));
  cv::rectangle(img, box, cv::Scalar(180, 180, 180), 1);
  cv::putText(img, fmt::format("{} (grid x {} m, z {} m)", title, step_x, step_z), {box.x + 5, box.y + 18},
              cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
}

}  // namespace

void PlotTrajectories(const std::string& png_path, const Trajectory& est, const Trajectory& gt,
                      const std::string& caption) {
  cv::Mat img(840, 1200, CV_8UC3, cv::Scalar(255, 255, 255));
  DrawPanel(img, cv::Rect(20, 40, 560, 760), est, gt, true, "top view, equal axes");
  DrawPanel(img, cv::Rect(620, 40, 560, 760), est, gt, false, "lateral axis stretched");
  cv::putText(img, caption, {20, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "red: VO   green: ground truth   camera frame of the first image (x right, z forward)", {20, 828},
              cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  if (!cv::imwrite(png_path, img)) throw Error(fmt::format("{}: cannot write the trajectory plot", png_path));
}

}  // namespace maploc::vo
