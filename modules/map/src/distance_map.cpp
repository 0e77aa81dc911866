#include "maploc/map/distance_map.hpp"

#include <algorithm>
#include <sstream>

#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/map/edt.hpp"

namespace maploc::map {

bool RasterParams::Validate(std::string* error) const {
  std::ostringstream e;
  if (!(resolution_m >= 0.01 && resolution_m <= 100.0))
    e << "raster.resolution_m = " << resolution_m << " (expected [0.01, 100] m); ";
  if (!(margin_m >= 0.0 && margin_m <= 10000.0)) e << "raster.margin_m = " << margin_m << " (expected [0, 10000] m); ";
  if (!(max_cells >= 4.0)) e << "raster.max_cells = " << max_cells << " (expected >= 4); ";
  std::string msg = e.str();
  if (msg.size() >= 2) msg.resize(msg.size() - 2);  // drop the last "; "
  if (error) *error = msg;
  return msg.empty();
}

void DistanceMap::SetGeometry(double x0, double y0, double res, int width, int height) {
  x0_ = x0;
  y0_ = y0;
  res_ = res;
  inv_res_ = 1.0 / res;
  width_ = width;
  height_ = height;
  gx_max_ = static_cast<float>(width - 1);
  gy_max_ = static_cast<float>(height - 1);
}

namespace {

// Samples every centre-line at res/2 and marks the cell of each sample; the cell keeps the id of
// the (last) segment through it for the tangent look-up (algorithms.md §3.1).
void RasteriseSeeds(const std::vector<RoadSegment>& segments, double x0, double y0, double res, double inv_res,
                    int w, int h, std::vector<uint8_t>* seeds, std::vector<int32_t>* seed_segment) {
  for (size_t i = 0; i < segments.size(); ++i) {
    const RoadSegment& s = segments[i];
    const int steps = static_cast<int>(std::ceil(s.length_m / (0.5 * res))) + 1;
    for (int k = 0; k <= steps; ++k) {
      const Eigen::Vector2d p = s.p_a + (s.p_b - s.p_a) * (static_cast<double>(k) / steps);
      const long ix = std::lround((p.x() - x0) * inv_res);
      const long iy = std::lround((p.y() - y0) * inv_res);
      if (ix < 0 || iy < 0 || ix >= w || iy >= h) continue;
      const size_t c = static_cast<size_t>(iy) * w + ix;
      (*seeds)[c] = 1;
      (*seed_segment)[c] = static_cast<int32_t>(i);
    }
  }
}

// The segment nearest to the centre p of cell (ix, iy) among the cell's EDT segment and those of
// its 4 neighbours (`nearest` holds a segment id per cell); its distance in *best [m].
int32_t NearestOfNeighbours(const std::vector<RoadSegment>& segments, const std::vector<int32_t>& nearest,
                            const Eigen::Vector2d& p, int ix, int iy, int w, int h, double* best) {
  const size_t c = static_cast<size_t>(iy) * w + ix;
  int32_t best_seg = nearest[c];
  *best = PointSegmentDistance(p, segments[best_seg].p_a, segments[best_seg].p_b);
  const int32_t cand[4] = {ix > 0 ? nearest[c - 1] : best_seg, ix + 1 < w ? nearest[c + 1] : best_seg,
                           iy > 0 ? nearest[c - w] : best_seg, iy + 1 < h ? nearest[c + w] : best_seg};
  for (int k = 0; k < 4; ++k) {
    if (cand[k] == best_seg) continue;
    const double d = PointSegmentDistance(p, segments[cand[k]].p_a, segments[cand[k]].p_b);
    if (d < *best) {
      *best = d;
      best_seg = cand[k];
    }
  }
  return best_seg;
}

}  // namespace

DistanceMap DistanceMap::Build(const RoadNetwork& network, const RasterParams& params) {
  const Eigen::Vector2d m = Eigen::Vector2d::Constant(params.margin_m);
  return Build(network, params, network.min_map() - m, network.max_map() + m);
}

DistanceMap DistanceMap::Build(const RoadNetwork& network, const RasterParams& params,
                               const Eigen::Vector2d& min_map, const Eigen::Vector2d& max_map) {
  std::string why;
  if (!params.Validate(&why)) throw Error(why);
  if (network.empty()) throw Error("distance map: the road network has no segments");
  const double res = params.resolution_m;
  const Eigen::Vector2d extent = max_map - min_map;
  if (!(extent.x() >= 0.0 && extent.y() >= 0.0)) throw Error("distance map: empty bounding box");
  // enough cells for the box (a 1e-9 slack keeps 1999.5 m / 0.5 m at 4000 cells), at least 2 x 2
  const double wd = std::max(2.0, std::ceil(extent.x() / res - 1e-9) + 1.0);
  const double hd = std::max(2.0, std::ceil(extent.y() / res - 1e-9) + 1.0);
  if (wd * hd > params.max_cells) {
    std::ostringstream e;
    e << "distance map: " << wd << " x " << hd << " cells at " << res << " m exceed raster.max_cells = "
      << params.max_cells << " (raise it, coarsen raster.resolution_m or crop the extract)";
    throw Error(e.str());
  }
  DistanceMap dm;
  const int w = static_cast<int>(wd), h = static_cast<int>(hd);
  dm.SetGeometry(min_map.x(), min_map.y(), res, w, h);
  const size_t n = static_cast<size_t>(w) * h;
  const auto& segments = network.segments();
  dm.segment_tangent_.resize(segments.size());
  for (size_t i = 0; i < segments.size(); ++i) dm.segment_tangent_[i] = segments[i].tangent.cast<float>();

  // 1. Seeds: the cells of the centre-lines.
  Stopwatch sw;
  std::vector<uint8_t> seeds(n, 0);
  std::vector<int32_t> seed_segment(n, -1);
  RasteriseSeeds(segments, dm.x0_, dm.y0_, res, dm.inv_res_, w, h, &seeds, &seed_segment);
  dm.stats_.rasterise_ms = sw.ElapsedMs();
  sw.Restart();
  if (std::find(seeds.begin(), seeds.end(), 1) == seeds.end())
    throw Error("distance map: no road segment lies inside the requested box");

  // 2. Exact EDT (in cells) with the nearest seed of every cell.
  std::vector<float> sq;
  std::vector<int32_t> nearest;
  SquaredEdt(seeds, w, h, params.subpixel_correction ? nullptr : &sq, &nearest);
  seeds = {};
  dm.stats_.edt_ms = sw.ElapsedMs();
  sw.Restart();

  // 3. Distance per cell. The EDT measures to the seed's pixel centre, off the centre-line by up
  //    to res/sqrt(2); the correction measures to the seed's segment itself instead, and also
  //    tries the segments of the 4 neighbours (near junctions the nearest seed pixel may belong
  //    to a segment that is not the nearest one). The cell keeps the segment that won.
  for (size_t c = 0; c < n; ++c) nearest[c] = seed_segment[nearest[c]];  // nearest[] = segment id
  seed_segment = {};
  dm.dist_m_.resize(n);
  dm.segment_id_.resize(n);
  for (int iy = 0; iy < h; ++iy) {
    const Eigen::Vector2d row_start(dm.x0_, dm.y0_ + iy * res);
    for (int ix = 0; ix < w; ++ix) {
      const size_t c = static_cast<size_t>(iy) * w + ix;
      if (!params.subpixel_correction) {
        dm.dist_m_[c] = static_cast<float>(std::sqrt(sq[c]) * res);
        dm.segment_id_[c] = nearest[c];
        continue;
      }
      const Eigen::Vector2d p(row_start.x() + ix * res, row_start.y());
      double best = 0.0;
      dm.segment_id_[c] = NearestOfNeighbours(segments, nearest, p, ix, iy, w, h, &best);
      dm.dist_m_[c] = static_cast<float>(best);
    }
  }
  dm.stats_.correct_ms = sw.ElapsedMs();
  return dm;
}

DistanceMap DistanceMap::FromArrays(double x0, double y0, double res, int width, int height,
                                    std::vector<float> dist_m, std::vector<int32_t> segment_id,
                                    std::vector<Eigen::Vector2f> segment_tangent) {
  const size_t n = static_cast<size_t>(width) * height;
  if (width < 2 || height < 2 || !(res > 0.0) || dist_m.size() != n || segment_id.size() != n)
    throw Error("distance map: inconsistent arrays (" + std::to_string(width) + " x " +
                std::to_string(height) + " cells, " + std::to_string(dist_m.size()) + " distances)");
  for (int32_t s : segment_id)
    if (s < -1 || s >= static_cast<int32_t>(segment_tangent.size()))
      throw Error("distance map: segment id " + std::to_string(s) + " out of range");
  DistanceMap dm;
  dm.SetGeometry(x0, y0, res, width, height);
  dm.dist_m_ = std::move(dist_m);
  dm.segment_id_ = std::move(segment_id);
  dm.segment_tangent_ = std::move(segment_tangent);
  return dm;
}

float DistanceMap::DistanceOutside(double x_m, double y_m) const {
  float ddx, ddy;
  return DistanceOutside(x_m, y_m, &ddx, &ddy);
}

float DistanceMap::DistanceOutside(double x_m, double y_m, float* ddx, float* ddy) const {
  if (dist_m_.empty()) {
    *ddx = *ddy = 0.0f;
    return std::numeric_limits<float>::infinity();
  }
  if (!std::isfinite(x_m) || !std::isfinite(y_m)) {
    *ddx = *ddy = 0.0f;
    return std::numeric_limits<float>::infinity();
  }
  // Clamp to the grid, interpolate there, add the straight distance from the clamped point.
  const double gx = std::clamp((x_m - x0_) * inv_res_, 0.0, static_cast<double>(gx_max_));
  const double gy = std::clamp((y_m - y0_) * inv_res_, 0.0, static_cast<double>(gy_max_));
  const int ix = std::min(static_cast<int>(gx), width_ - 2), iy = std::min(static_cast<int>(gy), height_ - 2);
  const float fx = static_cast<float>(gx - ix), fy = static_cast<float>(gy - iy);
  const float* p = dist_m_.data() + static_cast<size_t>(iy) * width_ + ix;
  const float d0 = p[0] + fx * (p[1] - p[0]);
  const float d1 = p[width_] + fx * (p[width_ + 1] - p[width_]);
  const float inside = d0 + fy * (d1 - d0);
  const double cx = x0_ + gx * res_, cy = y0_ + gy * res_;
  const double ox = x_m - cx, oy = y_m - cy, off = std::hypot(ox, oy);
  const float inv_res = static_cast<float>(inv_res_);
  const float gbx = ((1.0f - fy) * (p[1] - p[0]) + fy * (p[width_ + 1] - p[width_])) * inv_res;
  const float gby = (d1 - d0) * inv_res;
  // Along a clamped axis the border value does not change; the offset term's gradient does.
  *ddx = (ox != 0.0 ? 0.0f : gbx) + static_cast<float>(off > 0.0 ? ox / off : 0.0);
  *ddy = (oy != 0.0 ? 0.0f : gby) + static_cast<float>(off > 0.0 ? oy / off : 0.0);
  return inside + static_cast<float>(off);
}

}  // namespace maploc::map
