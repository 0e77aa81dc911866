#pragma once
// The one plotter: x/y line and point series in axes with ticks, labels and a legend, optionally
// over a map raster, drawn into a box of an image (several panels make one figure) or written as a
// PNG. PlotTrajectories is the VO report figure built from two such panels.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "maploc/eval/trajectory.hpp"

namespace maploc::eval {

struct Series {
  std::string label;
  std::vector<double> x, y;  // non-finite points are skipped
  cv::Scalar color;
  bool points = false;  // dots instead of a polyline
  int thickness = 2;
};

/// A raster under the axes: CV_8U, non-zero cells (roads) drawn grey, row 0 the southern row,
/// cell (0, 0) centred at (x0, y0), `res` metres per cell.
struct PlotBackground {
  const cv::Mat* raster = nullptr;
  double x0 = 0, y0 = 0, res = 1;
};

struct Axes {
  std::string title, xlabel, ylabel;
  bool equal_axes = false;  // one scale for x and y (maps, trajectories)
};

/// Draws the series into `box` of `img`: the frame is `box`, ticks, labels and title go in a
/// margin of ~110 px left, ~60 px above and ~80 px below it; the legend is in the top right.
void DrawPlot(cv::Mat& img, const cv::Rect& box, const Axes& axes, const std::vector<Series>& series,
              const PlotBackground& background = {});

/// One plot as a PNG (1400 x 800, or 1400 x 1400 with equal axes). Throws maploc::Error.
void PlotSeries(const std::string& png, const std::string& title, const std::string& xlabel,
                const std::string& ylabel, const std::vector<Series>& series, bool equal_axes = false,
                const cv::Mat* background = nullptr, double bg_x0 = 0, double bg_y0 = 0, double bg_res = 1);

/// The ground-plane (x right, z forward) tracks of the camera, est in red and gt in green (gt may
/// be empty): one panel with equal axes, one with the lateral axis stretched, and a caption.
/// Throws maploc::Error when the PNG cannot be written.
void PlotTrajectories(const std::string& png_path, const Trajectory& est, const Trajectory& gt,
                      const std::string& caption);

}  // namespace maploc::eval
