#include "maploc/mcl/pathmap/path_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/LU>

#include "maploc/common/error.hpp"

namespace maploc::pathmap {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

bool Fail(std::string* error, const std::string& msg) {
  if (error) *error = msg;
  return false;
}

bool Finite(double v) { return std::isfinite(v); }

double PointSegment(double px, double py, double ax, double ay, double bx, double by) {
  const double dx = bx - ax, dy = by - ay, l2 = dx * dx + dy * dy;
  const double t = l2 > 0.0 ? std::clamp(((px - ax) * dx + (py - ay) * dy) / l2, 0.0, 1.0) : 0.0;
  return std::hypot(px - ax - t * dx, py - ay - t * dy);
}

// Distance between the axis-aligned rectangle [x0, x1] x [y0, y1] and segment a-b: zero when
// they intersect, else the minimum over the endpoints to the rectangle and the corners to the
// segment (for two disjoint convex sets the closest pair has a vertex of one of them).
double RectSegmentDistance(double x0, double y0, double x1, double y1, double ax, double ay, double bx, double by) {
  auto inside = [&](double x, double y) { return x >= x0 && x <= x1 && y >= y0 && y <= y1; };
  if (inside(ax, ay) || inside(bx, by)) return 0.0;
  // Segment crossing a rectangle edge: Liang-Barsky clip of a-b against the rectangle.
  double t0 = 0.0, t1 = 1.0;
  const double dx = bx - ax, dy = by - ay;
  const double p[4] = {-dx, dx, -dy, dy}, q[4] = {ax - x0, x1 - ax, ay - y0, y1 - ay};
  bool clipped_away = false;
  for (int k = 0; k < 4 && !clipped_away; ++k) {
    if (p[k] == 0.0) {
      if (q[k] < 0.0) clipped_away = true;
    } else {
      const double r = q[k] / p[k];
      if (p[k] < 0.0) t0 = std::max(t0, r);
      else t1 = std::min(t1, r);
      if (t0 > t1) clipped_away = true;
    }
  }
  if (!clipped_away) return 0.0;
  auto rect_point = [&](double x, double y) {
    return std::hypot(std::max({x0 - x, 0.0, x - x1}), std::max({y0 - y, 0.0, y - y1}));
  };
  return std::min({rect_point(ax, ay), rect_point(bx, by), PointSegment(x0, y0, ax, ay, bx, by),
                   PointSegment(x1, y0, ax, ay, bx, by), PointSegment(x0, y1, ax, ay, bx, by),
                   PointSegment(x1, y1, ax, ay, bx, by)});
}

}  // namespace

bool PathMapData::Validate(std::string* error) const {
  const int32_t n = static_cast<int32_t>(nodes.size());
  for (int32_t i = 0; i < n; ++i) {
    const PathNode& p = nodes[i];
    if (!Finite(p.x) || !Finite(p.y) || !Finite(p.heading_rad))
      return Fail(error, "path map node " + std::to_string(i) + ": non-finite x, y or heading_rad");
    if (p.next < -1 || p.next >= n || p.next == i)
      return Fail(error, "path map node " + std::to_string(i) + ": next = " + std::to_string(p.next) +
                             ", expected -1 or another node index below " + std::to_string(n));
  }
  for (size_t i = 0; i < features.size(); ++i) {
    const MapFeature& f = features[i];
    if (!Finite(f.p_map.x()) || !Finite(f.p_map.y()))
      return Fail(error, "path map feature " + std::to_string(i) + ": non-finite x or y");
    const Eigen::Matrix2d& c = f.cov_m2;
    if (!c.allFinite() || c(0, 0) <= 0.0 || c.determinant() <= 0.0 || std::abs(c(0, 1) - c(1, 0)) > 1e-12)
      return Fail(error, "path map feature " + std::to_string(i) +
                             ": cov must be symmetric positive definite [m^2]");
  }
  if (!node_features.empty()) {
    if (node_features.size() != nodes.size())
      return Fail(error, "path map node_features: " + std::to_string(node_features.size()) +
                             " lists for " + std::to_string(nodes.size()) + " nodes (expected one per node or none)");
    for (size_t i = 0; i < node_features.size(); ++i)
      for (int32_t f : node_features[i])
        if (f < 0 || f >= static_cast<int32_t>(features.size()))
          return Fail(error, "path map node_features[" + std::to_string(i) + "]: feature index " +
                                 std::to_string(f) + " out of range");
  }
  return true;
}

bool PathIndexParams::Validate(std::string* error) const {
  const std::string e = params::Check(*this);
  return e.empty() || Fail(error, "path index " + e);
}

PathMapIndex::~PathMapIndex() = default;

// Segments of the index: consecutive nodes of each chain, with runs of (nearly) collinear
// nodes merged into one segment (tolerance simplify_tolerance_m, at most kMaxMergedM long). The
// Path-Map is resampled at ~1 m along straight centre-lines; merging cuts the candidates per
// grid cell several-fold and moves the distances by at most the tolerance. The original nodes
// stay addressable through seg_nodes_ (arc length along the merged segment -> node).
void PathMapIndex::BuildSegments() {
  constexpr double kMaxMergedM = 30.0;
  const auto& nodes = data_.nodes;
  const int32_t n = static_cast<int32_t>(nodes.size());
  std::vector<uint8_t> has_pred(n, 0), visited(n, 0);
  for (const PathNode& p : nodes)
    if (p.next >= 0) has_pred[p.next] = 1;
  const double tol = params_.simplify_tolerance_m;
  auto emit = [&](const std::vector<int32_t>& run) {
    const PathNode& a = nodes[run.front()];
    const PathNode& b = nodes[run.back()];
    const double dx = b.x - a.x, dy = b.y - a.y, len = std::hypot(dx, dy);
    Segment g{a.x, a.y, dx / len, dy / len, len, std::atan2(dy, dx), run.front(), run.back(),
              static_cast<int32_t>(seg_nodes_.size()), 0};
    for (int32_t k : run) seg_nodes_.push_back({(nodes[k].x - a.x) * g.ux + (nodes[k].y - a.y) * g.uy, k});
    g.node_end = static_cast<int32_t>(seg_nodes_.size());
    segments_.push_back(g);
  };
  auto walk = [&](int32_t a) {
    std::vector<int32_t> run;
    while (a >= 0 && !visited[a] && nodes[a].next >= 0) {
      visited[a] = 1;
      int32_t b = nodes[a].next;
      if (std::hypot(nodes[b].x - nodes[a].x, nodes[b].y - nodes[a].y) < 1e-6) {  // duplicate node
        a = b;
        continue;
      }
      run.assign({a, b});
      // Extend a -> b to a -> c while every node of the run stays within tol of the chord.
      for (int32_t c = nodes[b].next; c >= 0 && !visited[c] && tol > 0.0; c = nodes[c].next) {
        const double cx = nodes[c].x - nodes[a].x, cy = nodes[c].y - nodes[a].y, len = std::hypot(cx, cy);
        if (len > kMaxMergedM || len < 1e-6) break;
        const double ux = cx / len, uy = cy / len;
        bool ok = true;
        double last_t = 0.0;
        for (size_t k = 1; k < run.size() && ok; ++k) {
          const double rx = nodes[run[k]].x - nodes[a].x, ry = nodes[run[k]].y - nodes[a].y;
          const double t = rx * ux + ry * uy;
          ok = std::abs(rx * uy - ry * ux) <= tol && t >= last_t && t <= len;
          last_t = t;
        }
        if (!ok) break;
        run.push_back(c);
      }
      for (size_t k = 1; k + 1 < run.size(); ++k) visited[run[k]] = 1;
      emit(run);
      a = run.back();
    }
  };
  for (int32_t i = 0; i < n; ++i)
    if (!has_pred[i]) walk(i);
  for (int32_t i = 0; i < n; ++i) walk(i);  // closed loops (every node has a predecessor)
}

PathMapIndex::PathMapIndex(PathMapData data, const PathIndexParams& params)
    : data_(std::move(data)), params_(params) {
  std::string err;
  if (!params_.Validate(&err)) throw Error(err);
  if (!data_.Validate(&err)) throw Error(err);

  BuildSegments();
  if (segments_.empty())
    throw Error("path map has no segment (" + std::to_string(data_.nodes.size()) +
                " nodes; expected chains linked through PathNode::next)");
  cumulative_length_m_.reserve(segments_.size());
  for (const Segment& s : segments_) {
    cumulative_length_m_.push_back(total_length_m_);
    total_length_m_ += s.length_m;
  }

  // Grid over the segments' bounding box padded by the search radius.
  const double r = params_.search_radius_m, c = params_.cell_m;
  double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Segment& s : segments_) {
    const double bx = s.ax + s.ux * s.length_m, by = s.ay + s.uy * s.length_m;
    x0 = std::min({x0, s.ax, bx});
    x1 = std::max({x1, s.ax, bx});
    y0 = std::min({y0, s.ay, by});
    y1 = std::max({y1, s.ay, by});
  }
  grid_x0_ = x0 - r;
  grid_y0_ = y0 - r;
  const double w = (x1 - x0 + 2 * r) / c, h = (y1 - y0 + 2 * r) / c;
  if (w * h > 1.0e8)
    throw Error("path map extent " + std::to_string(x1 - x0) + " x " + std::to_string(y1 - y0) +
                " m is too large for a " + std::to_string(c) + " m segment grid (raise cell_m)");
  grid_w_ = static_cast<int32_t>(std::ceil(w)) + 1;
  grid_h_ = static_cast<int32_t>(std::ceil(h)) + 1;
  // A segment belongs to a cell when its distance to the cell centre is <= r + half diagonal,
  // which contains every segment within r of any point of the cell.
  const double reach = r + 0.5 * std::sqrt(2.0) * c;
  // Each cell keeps its candidates sorted by a lower bound of their distance to any point of the
  // cell, so a query stops as soon as the bound exceeds the best metric found so far.
  const double half_diag = 0.5 * std::sqrt(2.0) * c;
  std::vector<std::vector<std::pair<float, int32_t>>> cells(static_cast<size_t>(grid_w_) * grid_h_);
  for (int32_t si = 0; si < static_cast<int32_t>(segments_.size()); ++si) {
    const Segment& s = segments_[si];
    const double bx = s.ax + s.ux * s.length_m, by = s.ay + s.uy * s.length_m;
    const int32_t i0 = std::max(0, static_cast<int32_t>((std::min(s.ax, bx) - reach - grid_x0_) / c));
    const int32_t i1 = std::min(grid_w_ - 1, static_cast<int32_t>((std::max(s.ax, bx) + reach - grid_x0_) / c));
    const int32_t j0 = std::max(0, static_cast<int32_t>((std::min(s.ay, by) - reach - grid_y0_) / c));
    const int32_t j1 = std::min(grid_h_ - 1, static_cast<int32_t>((std::max(s.ay, by) + reach - grid_y0_) / c));
    for (int32_t j = j0; j <= j1; ++j) {
      for (int32_t i = i0; i <= i1; ++i) {
        const double px = grid_x0_ + (i + 0.5) * c, py = grid_y0_ + (j + 0.5) * c;
        const double t = std::clamp((px - s.ax) * s.ux + (py - s.ay) * s.uy, 0.0, s.length_m);
        const double dc = std::hypot(px - s.ax - t * s.ux, py - s.ay - t * s.uy);
        if (dc > reach) continue;
        // Exact distance between the cell rectangle and the segment (>= dc - half_diag); float
        // rounding must not raise the bound above the true distance: shave 1 mm.
        const double lb = std::max(0.0, RectSegmentDistance(px - 0.5 * c, py - 0.5 * c, px + 0.5 * c, py + 0.5 * c,
                                                            s.ax, s.ay, bx, by) - 1e-3);
        (void)half_diag;
        cells[static_cast<size_t>(j) * grid_w_ + i].push_back({static_cast<float>(lb * lb), si});
      }
    }
  }
  cell_begin_.resize(cells.size() + 1);
  cell_begin_[0] = 0;
  for (size_t k = 0; k < cells.size(); ++k) {
    std::sort(cells[k].begin(), cells[k].end());
    cell_begin_[k + 1] = cell_begin_[k] + static_cast<uint32_t>(cells[k].size());
    for (const auto& e : cells[k]) {
      cell_lower_bound2_.push_back(e.first);
      cell_segments_.push_back(e.second);
    }
  }

  feature_index_ = FeatureIndex(data_.features);
  node_feature_count_.assign(data_.nodes.size(), 0);
  if (!data_.node_features.empty()) {
    for (size_t i = 0; i < data_.nodes.size(); ++i)
      node_feature_count_[i] = static_cast<int32_t>(data_.node_features[i].size());
  } else if (!feature_index_.empty()) {
    for (size_t i = 0; i < data_.nodes.size(); ++i)
      node_feature_count_[i] = static_cast<int32_t>(feature_index_.CountWithinRadius(
          Eigen::Vector2d(data_.nodes[i].x, data_.nodes[i].y), params_.node_feature_radius_m));
  }
}

template <bool kUseHeading>
PathMatch PathMapIndex::NearestImpl(double x, double y, double heading_rad) const {
  PathMatch best;
  if (!std::isfinite(x) || !std::isfinite(y) || (kUseHeading && !std::isfinite(heading_rad))) return best;
  const double fi = (x - grid_x0_) / params_.cell_m, fj = (y - grid_y0_) / params_.cell_m;
  if (!(fi >= 0.0 && fj >= 0.0 && fi < grid_w_ && fj < grid_h_)) return best;
  const size_t cell = static_cast<size_t>(fj) * grid_w_ + static_cast<size_t>(fi);
  const double r2 = params_.search_radius_m * params_.search_radius_m;
  const double wdeg = params_.heading_weight_m_per_deg * kRadToDeg;  // [m per rad]
  double best_metric = std::numeric_limits<double>::infinity();
  int32_t best_seg = -1;
  double best_t = 0.0, best_d2 = 0.0;
  // Heading difference wrapped with two compares (segment headings and the wrapped query lie
  // in [-pi, pi]), cheaper than fmod in this inner loop.
  const double h = kUseHeading ? WrapAngle(heading_rad) : 0.0;
  for (uint32_t k = cell_begin_[cell]; k < cell_begin_[cell + 1]; ++k) {
    if (cell_lower_bound2_[k] >= best_metric) break;  // sorted: no later candidate can win
    const Segment& s = segments_[cell_segments_[k]];
    const double rx = x - s.ax, ry = y - s.ay;
    const double t = std::clamp(rx * s.ux + ry * s.uy, 0.0, s.length_m);
    const double ex = rx - t * s.ux, ey = ry - t * s.uy;
    const double d2 = ex * ex + ey * ey;
    if (d2 > r2) continue;
    double metric = d2;
    if (kUseHeading) {
      double dpsi = h - s.heading_rad;
      if (dpsi > M_PI) dpsi -= 2.0 * M_PI;
      if (dpsi < -M_PI) dpsi += 2.0 * M_PI;
      dpsi *= wdeg;
      metric += dpsi * dpsi;
    }
    if (metric < best_metric) {
      best_metric = metric;
      best_seg = cell_segments_[k];
      best_t = t;
      best_d2 = d2;
    }
  }
  if (best_seg < 0) return best;
  const Segment& s = segments_[best_seg];
  best.found = true;
  best.segment = best_seg;
  // Nearest original node by arc length along the (merged) segment.
  const SegNode* nb = seg_nodes_.data() + s.node_begin;
  const SegNode* ne = seg_nodes_.data() + s.node_end;
  const SegNode* it = std::lower_bound(nb, ne, best_t, [](const SegNode& q, double t) { return q.t < t; });
  if (it == ne) --it;
  if (it != nb && best_t - (it - 1)->t <= it->t - best_t) --it;  // ties go to the earlier node
  best.node = it->node;
  best.foot_x = s.ax + best_t * s.ux;
  best.foot_y = s.ay + best_t * s.uy;
  best.heading_rad = s.heading_rad;
  best.distance_m = std::sqrt(best_d2);
  best.metric = best_metric;
  return best;
}

PathMatch PathMapIndex::Nearest(double x, double y, double heading_rad) const {
  return NearestImpl<true>(x, y, heading_rad);
}
PathMatch PathMapIndex::NearestPosition(double x, double y) const { return NearestImpl<false>(x, y, 0.0); }

size_t PathMapIndex::NearestFeatures(double x, double y, size_t k, int32_t* indices, double* dist2) const {
  if (feature_index_.empty() || k == 0 || !std::isfinite(x) || !std::isfinite(y)) return 0;
  constexpr size_t kMaxK = 16;
  k = std::min(k, kMaxK);
  uint32_t idx[kMaxK];
  double d2[kMaxK];
  const size_t n = feature_index_.KNearest(Eigen::Vector2d(x, y), k, idx, d2);
  for (size_t i = 0; i < n; ++i) {
    indices[i] = static_cast<int32_t>(idx[i]);
    dist2[i] = d2[i];
  }
  return n;
}

SE2 PathMapIndex::PoseAtArcLength(double s) const {
  s = std::clamp(s, 0.0, std::nextafter(total_length_m_, 0.0));
  const size_t i = static_cast<size_t>(
      std::upper_bound(cumulative_length_m_.begin(), cumulative_length_m_.end(), s) - cumulative_length_m_.begin() - 1);
  const Segment& g = segments_[i];
  const double t = s - cumulative_length_m_[i];
  return SE2(g.ax + t * g.ux, g.ay + t * g.uy, g.heading_rad);
}

}  // namespace maploc::pathmap
