#pragma once
// Road raster of the network: per cell the distance to the nearest drivable centre-line [m]
// (exact EDT + sub-pixel correction to the seed's segment), the id of that segment, hence the
// road tangent. Cells are centred on origin_map() + (ix, iy) * resolution_m(), row-major from
// the south-west corner (iy = 0 is the southern row). Look-ups are inline bilinear on a flat
// float grid (~3-5 ns, `maploc bench map`).
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/params.hpp"
#include "maploc/map/road_network.hpp"

namespace maploc::map {

struct RasterParams {
  double resolution_m = 0.5;      // cell size [m] (algorithms.md §3.1: 0.25-1 m)
  double margin_m = 50.0;         // grid extends this far beyond the road bounding box [m]
  double max_cells = 80e6;        // refuse larger grids (memory: 8 bytes per cell) [-]
  bool subpixel_correction = true;  // distance to the seed's segment instead of its pixel centre
  bool Validate(std::string* error) const;

  template <typename A>
  void Serialize(A* a) {
    a->Visit("resolution_m", &resolution_m, "m", "cell size", params::Between(0.01, 100.0));
    a->Visit("margin_m", &margin_m, "m", "grid extends this far beyond the road bounding box",
             params::Between(0.0, 10000.0));
    a->Visit("max_cells", &max_cells, "-", "refuse larger grids (8 bytes per cell)", params::AtLeast(4.0));
    a->Visit("subpixel_correction", &subpixel_correction, "-",
             "distance to the seed's segment instead of its pixel centre");
  }
};

class DistanceMap {
 public:
  DistanceMap() = default;
  /// Grid over the network's bounding box + margin. Throws maploc::Error when the network is
  /// empty or the grid exceeds max_cells.
  static DistanceMap Build(const RoadNetwork& network, const RasterParams& params);
  /// Grid over an explicit box [min_map, max_map] (benchmarks, tiles). Roads outside the box do
  /// not seed the raster, so near its border distances can exceed the true ones.
  static DistanceMap Build(const RoadNetwork& network, const RasterParams& params,
                           const Eigen::Vector2d& min_map, const Eigen::Vector2d& max_map);

  /// Bilinear distance to the nearest centre-line [m]. Outside the grid: the value at the
  /// nearest border point plus the distance to it (an upper bound by the triangle inequality).
  inline float Distance(double x_m, double y_m) const {
    const float gx = static_cast<float>((x_m - x0_) * inv_res_);
    const float gy = static_cast<float>((y_m - y0_) * inv_res_);
    if (!(gx >= 0.0f && gy >= 0.0f && gx < gx_max_ && gy < gy_max_)) return DistanceOutside(x_m, y_m);
    const int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
    const float fx = gx - static_cast<float>(ix), fy = gy - static_cast<float>(iy);
    const float* p = dist_m_.data() + static_cast<size_t>(iy) * width_ + ix;
    const float d0 = p[0] + fx * (p[1] - p[0]);
    const float d1 = p[width_] + fx * (p[width_ + 1] - p[width_]);
    return d0 + fy * (d1 - d0);
  }
  /// Same, with the gradient of the bilinear patch [m/m] (undefined exactly on cell borders).
  inline float Distance(double x_m, double y_m, float* ddx, float* ddy) const {
    const float gx = static_cast<float>((x_m - x0_) * inv_res_);
    const float gy = static_cast<float>((y_m - y0_) * inv_res_);
    if (!(gx >= 0.0f && gy >= 0.0f && gx < gx_max_ && gy < gy_max_))
      return DistanceOutside(x_m, y_m, ddx, ddy);
    const int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
    const float fx = gx - static_cast<float>(ix), fy = gy - static_cast<float>(iy);
    const float* p = dist_m_.data() + static_cast<size_t>(iy) * width_ + ix;
    const float d0 = p[0] + fx * (p[1] - p[0]);
    const float d1 = p[width_] + fx * (p[width_ + 1] - p[width_]);
    const float inv_res = static_cast<float>(inv_res_);
    *ddx = ((1.0f - fy) * (p[1] - p[0]) + fy * (p[width_ + 1] - p[width_])) * inv_res;
    *ddy = (d1 - d0) * inv_res;
    return d0 + fy * (d1 - d0);
  }

  /// Nearest cell of a point (clamped to the grid).
  inline int CellIndex(double x_m, double y_m) const {
    int ix = static_cast<int>(std::floor((x_m - x0_) * inv_res_ + 0.5));
    int iy = static_cast<int>(std::floor((y_m - y0_) * inv_res_ + 0.5));
    ix = ix < 0 ? 0 : (ix >= width_ ? width_ - 1 : ix);
    iy = iy < 0 ? 0 : (iy >= height_ ? height_ - 1 : iy);
    return iy * width_ + ix;
  }
  /// Segment (index into the network's segments()) nearest to the point's cell, -1 if none.
  inline int SegmentAt(double x_m, double y_m) const { return segment_id_[CellIndex(x_m, y_m)]; }
  /// Unit road tangent (direction a -> b of the nearest segment) at the point's cell; the road
  /// direction is defined modulo pi for two-way roads.
  inline Eigen::Vector2f TangentAt(double x_m, double y_m) const {
    const int s = SegmentAt(x_m, y_m);
    return s >= 0 ? segment_tangent_[s] : Eigen::Vector2f(1.0f, 0.0f);
  }
  /// Heading of TangentAt [rad], CCW from east.
  inline float TangentHeadingAt(double x_m, double y_m) const {
    const Eigen::Vector2f t = TangentAt(x_m, y_m);
    return std::atan2(t.y(), t.x());
  }

  int width() const { return width_; }
  int height() const { return height_; }
  double resolution_m() const { return res_; }
  Eigen::Vector2d origin_map() const { return {x0_, y0_}; }  // centre of cell (0, 0)
  Eigen::Vector2d CellCentre(int ix, int iy) const { return {x0_ + ix * res_, y0_ + iy * res_}; }
  float CellDistance(int ix, int iy) const { return dist_m_[static_cast<size_t>(iy) * width_ + ix]; }
  int CellSegment(int ix, int iy) const { return segment_id_[static_cast<size_t>(iy) * width_ + ix]; }
  const std::vector<float>& distances_m() const { return dist_m_; }
  const std::vector<int32_t>& segment_ids() const { return segment_id_; }
  const std::vector<Eigen::Vector2f>& segment_tangents() const { return segment_tangent_; }
  bool empty() const { return dist_m_.empty(); }

  /// Build timing of the last Build() [ms]: rasterise, EDT, correction.
  struct BuildStats { double rasterise_ms = 0, edt_ms = 0, correct_ms = 0; };
  const BuildStats& build_stats() const { return stats_; }

  /// For the cache: adopt raw arrays (sizes are checked, throws maploc::Error).
  static DistanceMap FromArrays(double x0, double y0, double res, int width, int height,
                                std::vector<float> dist_m, std::vector<int32_t> segment_id,
                                std::vector<Eigen::Vector2f> segment_tangent);

 private:
  void SetGeometry(double x0, double y0, double res, int width, int height);
  float DistanceOutside(double x_m, double y_m) const;
  float DistanceOutside(double x_m, double y_m, float* ddx, float* ddy) const;

  double x0_ = 0.0, y0_ = 0.0, res_ = 1.0, inv_res_ = 1.0;
  int width_ = 0, height_ = 0;
  float gx_max_ = 0.0f, gy_max_ = 0.0f;  // width-1, height-1: last cell a patch can start at
  std::vector<float> dist_m_;
  std::vector<int32_t> segment_id_;
  std::vector<Eigen::Vector2f> segment_tangent_;
  BuildStats stats_;
};

}  // namespace maploc::map
