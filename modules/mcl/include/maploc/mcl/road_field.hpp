#pragma once
// A non-owning view of the road distance map the chamfer matching needs (paper A, §2.2 "road
// edge map"): a flat row-major float grid of the distance to the nearest road centre-line and a
// road-tangent look-up. The core stays independent of how the map was built: the factory wraps
// maploc::map::DistanceMap (modules/map), tests wrap an analytic grid.
#include <cmath>
#include <functional>
#include <vector>

#include <Eigen/Core>

namespace maploc::mcl {

struct RoadField {
  const float* dist_m = nullptr;  // width * height cells, row-major, iy = 0 the southern row [m]
  int width = 0;
  int height = 0;
  double x0_m = 0.0;  // map position of the centre of cell (0, 0) [m]
  double y0_m = 0.0;
  double resolution_m = 1.0;  // cell size [m]
  /// Road direction at a map point [rad], defined modulo pi (two-way roads).
  std::function<double(double x_m, double y_m)> tangent_heading_rad;

  bool valid() const { return dist_m != nullptr && width >= 2 && height >= 2 && resolution_m > 0; }
  bool Inside(double x_m, double y_m) const {
    const double gx = (x_m - x0_m) / resolution_m, gy = (y_m - y0_m) / resolution_m;
    return gx >= 0.0 && gy >= 0.0 && gx < width - 1 && gy < height - 1;
  }
  /// Bilinear distance [m]; `outside` is returned for points off the grid.
  float Distance(double x_m, double y_m, float outside) const {
    const double gx = (x_m - x0_m) / resolution_m, gy = (y_m - y0_m) / resolution_m;
    if (!(gx >= 0.0 && gy >= 0.0 && gx < width - 1 && gy < height - 1)) return outside;
    const int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
    const float fx = static_cast<float>(gx - ix), fy = static_cast<float>(gy - iy);
    const float* p = dist_m + static_cast<size_t>(iy) * width + ix;
    const float d0 = p[0] + fx * (p[1] - p[0]);
    const float d1 = p[width] + fx * (p[width + 1] - p[width]);
    return d0 + fy * (d1 - d0);
  }
  Eigen::Vector2d CellCentre(int ix, int iy) const {
    return {x0_m + ix * resolution_m, y0_m + iy * resolution_m};
  }
  float Cell(int ix, int iy) const { return dist_m[static_cast<size_t>(iy) * width + ix]; }
};

/// A RoadField that owns its grid (tests, crops for the Fig. 4 benchmark).
struct OwnedRoadField {
  OwnedRoadField() = default;
  OwnedRoadField(const OwnedRoadField&) = delete;  // field.dist_m points into dist_m
  OwnedRoadField& operator=(const OwnedRoadField&) = delete;
  OwnedRoadField(OwnedRoadField&&) = default;      // a moved vector keeps its buffer
  OwnedRoadField& operator=(OwnedRoadField&&) = default;
  std::vector<float> dist_m;
  RoadField field;
  /// Fills the grid from a distance function f(x, y) over [x0, x0 + (w-1) res] x [...].
  static OwnedRoadField FromFunction(double x0_m, double y0_m, double resolution_m, int width,
                                     int height, const std::function<float(double, double)>& f,
                                     std::function<double(double, double)> tangent);
  /// Crop of another field (cells [ix0, ix0 + w) x [iy0, iy0 + h)), same tangent look-up.
  static OwnedRoadField Crop(const RoadField& src, int ix0, int iy0, int width, int height);
};

}  // namespace maploc::mcl
