// Small PNG line plots with OpenCV (trajectories on the map, error over distance, Fig. 2, Fig. 4).
#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "maploc/common/error.hpp"
#include "mcl_tools.hpp"

namespace maploc::mcl {

namespace {
double NiceStep(double range) {
  const double raw = range / 6.0;
  const double p = std::pow(10.0, std::floor(std::log10(std::max(raw, 1e-12))));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * p) return m * p;
  return 10 * p;
}
}  // namespace

void PlotSeries(const std::string& png, const std::string& title, const std::string& xlabel,
                const std::string& ylabel, const std::vector<Series>& series, bool equal_axes,
                const cv::Mat* bg, double bg_x0, double bg_y0, double bg_res) {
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
  const int W = 1400, H = equal_axes ? 1400 : 800, L = 110, R = 30, T = 60, B = 80;
  const int pw = W - L - R, ph = H - T - B;
  double sx = pw / (x1 - x0), sy = ph / (y1 - y0);
  if (equal_axes) {
    const double s = std::min(sx, sy);
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    sx = sy = s;
    x0 = cx - pw / (2 * s); x1 = cx + pw / (2 * s);
    y0 = cy - ph / (2 * s); y1 = cy + ph / (2 * s);
  }
  auto P = [&](double x, double y) {
    return cv::Point(static_cast<int>(L + (x - x0) * sx), static_cast<int>(T + ph - (y - y0) * sy));
  };
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  if (bg && !bg->empty()) {
    // Background raster (CV_8U, 255 = road), row 0 = southern row at bg_y0.
    for (int py = T; py < T + ph; ++py)
      for (int px = L; px < L + pw; ++px) {
        const double x = x0 + (px - L) / sx, y = y0 + (T + ph - py) / sy;
        const int ix = static_cast<int>(std::lround((x - bg_x0) / bg_res));
        const int iy = static_cast<int>(std::lround((y - bg_y0) / bg_res));
        if (ix >= 0 && iy >= 0 && ix < bg->cols && iy < bg->rows && bg->at<uint8_t>(iy, ix))
          img.at<cv::Vec3b>(py, px) = cv::Vec3b(200, 200, 200);
      }
  }
  cv::rectangle(img, cv::Point(L, T), cv::Point(L + pw, T + ph), cv::Scalar(0, 0, 0), 1);
  const double stx = NiceStep(x1 - x0), sty = NiceStep(y1 - y0);
  for (double v = std::ceil(x0 / stx) * stx; v <= x1; v += stx) {
    const cv::Point p = P(v, y0);
    cv::line(img, p, cv::Point(p.x, p.y + 6), cv::Scalar(0, 0, 0));
    cv::putText(img, fmt::format("{:g}", v), cv::Point(p.x - 20, p.y + 26), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0));
  }
  for (double v = std::ceil(y0 / sty) * sty; v <= y1; v += sty) {
    const cv::Point p = P(x0, v);
    cv::line(img, p, cv::Point(p.x - 6, p.y), cv::Scalar(0, 0, 0));
    cv::putText(img, fmt::format("{:g}", v), cv::Point(p.x - 90, p.y + 5), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0));
  }
  cv::putText(img, title, cv::Point(L, 35), cv::FONT_HERSHEY_SIMPLEX, 0.8, cv::Scalar(0, 0, 0), 2);
  cv::putText(img, xlabel, cv::Point(L + pw / 2 - 60, H - 25), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0));
  cv::putText(img, ylabel, cv::Point(5, T - 10), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0));
  int legend_y = T + 25;
  for (const auto& s : series) {
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) pts.push_back(P(s.x[i], s.y[i]));
    if (s.points) {
      for (const auto& p : pts) cv::circle(img, p, 3, s.color, cv::FILLED);
    } else if (pts.size() >= 2) {
      cv::polylines(img, pts, false, s.color, s.thickness, cv::LINE_AA);
    }
    cv::line(img, cv::Point(L + pw - 330, legend_y - 5), cv::Point(L + pw - 300, legend_y - 5), s.color, 3);
    cv::putText(img, s.label, cv::Point(L + pw - 290, legend_y), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0));
    legend_y += 24;
  }
  if (!cv::imwrite(png, img)) throw Error(png + ": cannot write the PNG");
}

}  // namespace maploc::mcl
