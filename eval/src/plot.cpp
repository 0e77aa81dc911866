#include "maploc/eval/plot.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "maploc/common/error.hpp"

namespace maploc::eval {
namespace {

const cv::Scalar kBlack(0, 0, 0);

// A tick spacing of 1, 2 or 5 times a power of ten giving about six ticks over `range`.
double NiceStep(double range) {
  const double raw = range / 6.0;
  const double p = std::pow(10.0, std::floor(std::log10(std::max(raw, 1e-12))));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * p) return m * p;
  return 10 * p;
}

// Data window [x0, x1] x [y0, y1] shown in a pixel box, and the mapping between the two.
struct View {
  cv::Rect box;
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0, sx = 1, sy = 1;
  cv::Point ToPixel(double x, double y) const {
    return cv::Point(static_cast<int>(box.x + (x - x0) * sx), static_cast<int>(box.y + box.height - (y - y0) * sy));
  }
};

// The finite extent of the series plus a 5% margin (2 units when flat); with equal axes the
// tighter scale wins and the other axis widens about its centre.
View FitView(const cv::Rect& box, const std::vector<Series>& series, bool equal_axes) {
  View v;
  v.box = box;
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& s : series)
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]); x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]); y1 = std::max(y1, s.y[i]);
    }
  if (!(x1 > x0)) { x0 -= 1; x1 += 1; }
  if (!(y1 > y0)) { y0 -= 1; y1 += 1; }
  const double mx = 0.05 * (x1 - x0), my = 0.05 * (y1 - y0);
  x0 -= mx; x1 += mx; y0 -= my; y1 += my;
  const int pw = box.width, ph = box.height;
  double sx = pw / (x1 - x0), sy = ph / (y1 - y0);
  if (equal_axes) {
    const double s = std::min(sx, sy);
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    sx = sy = s;
    x0 = cx - pw / (2 * s); x1 = cx + pw / (2 * s);
    y0 = cy - ph / (2 * s); y1 = cy + ph / (2 * s);
  }
  v.x0 = x0; v.x1 = x1; v.y0 = y0; v.y1 = y1; v.sx = sx; v.sy = sy;
  return v;
}

void DrawBackground(cv::Mat& img, const View& v, const PlotBackground& bg) {
  if (!bg.raster || bg.raster->empty()) return;
  const cv::Rect& b = v.box;
  for (int py = b.y; py < b.y + b.height; ++py)
    for (int px = b.x; px < b.x + b.width; ++px) {
      const double x = v.x0 + (px - b.x) / v.sx, y = v.y0 + (b.y + b.height - py) / v.sy;
      const int ix = static_cast<int>(std::lround((x - bg.x0) / bg.res));
      const int iy = static_cast<int>(std::lround((y - bg.y0) / bg.res));
      if (ix >= 0 && iy >= 0 && ix < bg.raster->cols && iy < bg.raster->rows && bg.raster->at<uint8_t>(iy, ix))
        img.at<cv::Vec3b>(py, px) = cv::Vec3b(200, 200, 200);
    }
}

void DrawFrameAndTicks(cv::Mat& img, const View& v) {
  cv::rectangle(img, v.box.tl(), v.box.br(), kBlack, 1);
  const double stx = NiceStep(v.x1 - v.x0), sty = NiceStep(v.y1 - v.y0);
  // Ticks at integer multiples of the step: no accumulated rounding (-5.55e-17) or "-0" labels.
  for (long k = static_cast<long>(std::ceil(v.x0 / stx)); k * stx <= v.x1; ++k) {
    const double t = k * stx;
    const cv::Point p = v.ToPixel(t, v.y0);
    cv::line(img, p, cv::Point(p.x, p.y + 6), kBlack);
    cv::putText(img, fmt::format("{:g}", t), cv::Point(p.x - 20, p.y + 26), cv::FONT_HERSHEY_SIMPLEX, 0.5, kBlack);
  }
  for (long k = static_cast<long>(std::ceil(v.y0 / sty)); k * sty <= v.y1; ++k) {
    const double t = k * sty;
    const cv::Point p = v.ToPixel(v.x0, t);
    cv::line(img, p, cv::Point(p.x - 6, p.y), kBlack);
    cv::putText(img, fmt::format("{:g}", t), cv::Point(p.x - 90, p.y + 5), cv::FONT_HERSHEY_SIMPLEX, 0.5, kBlack);
  }
}

void DrawLabels(cv::Mat& img, const cv::Rect& box, const Axes& axes) {
  cv::putText(img, axes.title, cv::Point(box.x, box.y - 25), cv::FONT_HERSHEY_SIMPLEX, 0.8, kBlack, 2);
  cv::putText(img, axes.xlabel, cv::Point(box.x + box.width / 2 - 60, box.y + box.height + 55),
              cv::FONT_HERSHEY_SIMPLEX, 0.6, kBlack);
  cv::putText(img, axes.ylabel, cv::Point(box.x - 105, box.y - 10), cv::FONT_HERSHEY_SIMPLEX, 0.6, kBlack);
}

void DrawSeriesAndLegend(cv::Mat& img, const View& v, const std::vector<Series>& series) {
  const cv::Rect& b = v.box;
  int legend_y = b.y + 25;
  for (const auto& s : series) {
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) pts.push_back(v.ToPixel(s.x[i], s.y[i]));
    if (s.points) {
      for (const auto& p : pts) cv::circle(img, p, 3, s.color, cv::FILLED);
    } else if (pts.size() >= 2) {
      cv::polylines(img, pts, false, s.color, s.thickness, cv::LINE_AA);
    }
    cv::line(img, cv::Point(b.x + b.width - 330, legend_y - 5), cv::Point(b.x + b.width - 300, legend_y - 5), s.color, 3);
    cv::putText(img, s.label, cv::Point(b.x + b.width - 290, legend_y), cv::FONT_HERSHEY_SIMPLEX, 0.55, kBlack);
    legend_y += 24;
  }
}

}  // namespace

void DrawPlot(cv::Mat& img, const cv::Rect& box, const Axes& axes, const std::vector<Series>& series,
              const PlotBackground& background) {
  const View v = FitView(box, series, axes.equal_axes);
  DrawBackground(img, v, background);
  DrawFrameAndTicks(img, v);
  DrawLabels(img, box, axes);
  DrawSeriesAndLegend(img, v, series);
}

void PlotSeries(const std::string& png, const std::string& title, const std::string& xlabel,
                const std::string& ylabel, const std::vector<Series>& series, bool equal_axes,
                const cv::Mat* background, double bg_x0, double bg_y0, double bg_res) {
  const int W = 1400, H = equal_axes ? 1400 : 800, L = 110, R = 30, T = 60, B = 80;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  DrawPlot(img, cv::Rect(L, T, W - L - R, H - T - B), Axes{title, xlabel, ylabel, equal_axes}, series,
           PlotBackground{background, bg_x0, bg_y0, bg_res});
  if (!cv::imwrite(png, img)) throw Error(png + ": cannot write the PNG");
}

}  // namespace maploc::eval
