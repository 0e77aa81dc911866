#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "maploc/common/error.hpp"
#include "maploc/eval/plot.hpp"

namespace maploc::eval {
namespace {
// The ground-plane track: camera x (right) horizontally, z (forward) up.
Series GroundTrack(const std::string& label, const Trajectory& t, const cv::Scalar& color) {
  Series s{label, {}, {}, color, false, 2};
  for (const auto& T : t) {
    s.x.push_back(T.translation().x());
    s.y.push_back(T.translation().z());
  }
  return s;
}
}  // namespace

void PlotTrajectories(const std::string& png_path, const Trajectory& est, const Trajectory& gt,
                      const std::string& caption) {
  std::vector<Series> series;
  if (!gt.empty()) series.push_back(GroundTrack("ground truth", gt, cv::Scalar(0, 160, 0)));
  series.push_back(GroundTrack("VO", est, cv::Scalar(0, 0, 220)));
  cv::Mat img(900, 1400, CV_8UC3, cv::Scalar(255, 255, 255));
  DrawPlot(img, cv::Rect(110, 90, 560, 700), Axes{"top view, equal axes", "x [m]", "z [m]", true}, series);
  DrawPlot(img, cv::Rect(800, 90, 560, 700), Axes{"lateral axis stretched", "x [m]", "z [m]", false}, series);
  cv::putText(img, caption, {20, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "camera frame of the first image (x right, z forward)", {20, 885}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  if (!cv::imwrite(png_path, img)) throw Error(png_path + ": cannot write the trajectory plot");
}

}  // namespace maploc::eval
