#include "maploc/map/road_network.hpp"

#include <algorithm>
#include <unordered_map>

#include "maploc/common/error.hpp"
#include "maploc/common/se2.hpp"

namespace maploc::map {
namespace {

void AddSegment(std::vector<RoadSegment>* segments, const std::vector<RoadNode>& nodes, int a, int b, int way) {
  RoadSegment s;
  s.node_a = a;
  s.node_b = b;
  s.way = way;
  s.p_a = nodes[a].p_map;
  s.p_b = nodes[b].p_map;
  const Eigen::Vector2d d = s.p_b - s.p_a;
  s.length_m = d.norm();
  s.tangent = d / s.length_m;
  s.heading_rad = std::atan2(d.y(), d.x());
  segments->push_back(s);
}

}  // namespace

RoadNetwork RoadNetwork::Build(const OsmExtract& extract, const Projection& projection) {
  RoadNetwork net;
  std::unordered_map<int64_t, int> node_index;
  for (const OsmWay& w : extract.ways) {
    RoadWay way;
    way.osm_id = w.osm_id;
    way.highway = w.highway;
    way.name = w.name;
    way.oneway = w.oneway;
    way.lanes = w.lanes;
    way.width_m = w.width_m;
    way.half_width_m = w.half_width_m;
    way.first_segment = static_cast<int>(net.segments_.size());
    const int way_index = static_cast<int>(net.ways_.size());
    int prev = -1;
    for (size_t i = 0; i < w.nodes.size(); ++i) {
      auto [it, inserted] = node_index.emplace(w.node_ids[i], static_cast<int>(net.nodes_.size()));
      if (inserted) net.nodes_.push_back({w.node_ids[i], projection.Forward(w.nodes[i])});
      const int cur = it->second;
      if (prev >= 0 && cur != prev && (net.nodes_[cur].p_map - net.nodes_[prev].p_map).norm() > 1e-6)
        AddSegment(&net.segments_, net.nodes_, prev, cur, way_index);
      if (prev < 0 || cur != prev) prev = cur;
    }
    way.num_segments = static_cast<int>(net.segments_.size()) - way.first_segment;
    if (way.num_segments > 0) net.ways_.push_back(way);
  }
  net.BuildIndex();
  return net;
}

RoadNetwork RoadNetwork::FromPolylines(const std::vector<PolylineWay>& ways) {
  RoadNetwork net;
  int64_t next_id = 1;
  for (const PolylineWay& pw : ways) {
    if (pw.points_map.size() < 2) throw Error("RoadNetwork::FromPolylines: a way needs >= 2 points");
    RoadWay way;
    way.osm_id = next_id;
    way.highway = pw.highway;
    way.oneway = pw.oneway;
    way.half_width_m = pw.half_width_m;
    way.first_segment = static_cast<int>(net.segments_.size());
    const int way_index = static_cast<int>(net.ways_.size());
    int prev = -1;
    for (const Eigen::Vector2d& p : pw.points_map) {
      const int cur = static_cast<int>(net.nodes_.size());
      net.nodes_.push_back({next_id++, p});
      if (prev >= 0 && (p - net.nodes_[prev].p_map).norm() > 1e-9)
        AddSegment(&net.segments_, net.nodes_, prev, cur, way_index);
      prev = cur;
    }
    way.num_segments = static_cast<int>(net.segments_.size()) - way.first_segment;
    net.ways_.push_back(way);
  }
  net.BuildIndex();
  return net;
}

double RoadNetwork::TotalLengthM() const {
  double sum = 0.0;
  for (const RoadSegment& s : segments_) sum += s.length_m;
  return sum;
}

void RoadNetwork::BuildIndex() {
  node_segments_.assign(nodes_.size(), {});
  for (size_t i = 0; i < segments_.size(); ++i) {
    node_segments_[segments_[i].node_a].push_back(static_cast<int>(i));
    node_segments_[segments_[i].node_b].push_back(static_cast<int>(i));
  }
  if (nodes_.empty()) {
    bw_ = bh_ = 0;
    bucket_start_.assign(1, 0);
    bucket_items_.clear();
    return;
  }
  min_map_ = max_map_ = nodes_[0].p_map;
  for (const RoadNode& n : nodes_) {
    min_map_ = min_map_.cwiseMin(n.p_map);
    max_map_ = max_map_.cwiseMax(n.p_map);
  }
  // ~4 segments per bucket on average, clamped to [5, 200] m and at most 4M buckets.
  const Eigen::Vector2d extent = (max_map_ - min_map_).cwiseMax(1.0);
  const double area = extent.x() * extent.y();
  bucket_m_ = std::clamp(std::sqrt(area * 4.0 / std::max<size_t>(segments_.size(), 1)), 5.0, 200.0);
  bucket_m_ = std::max(bucket_m_, std::sqrt(area / 4e6));
  bucket_origin_ = min_map_ - Eigen::Vector2d::Constant(bucket_m_);
  bw_ = static_cast<int>(std::ceil((extent.x() + 2 * bucket_m_) / bucket_m_)) + 1;
  bh_ = static_cast<int>(std::ceil((extent.y() + 2 * bucket_m_) / bucket_m_)) + 1;
  std::vector<int> counts(static_cast<size_t>(bw_) * bh_ + 1, 0);
  auto for_each_bucket = [&](const RoadSegment& s, auto&& fn) {
    const Eigen::Vector2d lo = (s.p_a.cwiseMin(s.p_b) - bucket_origin_) / bucket_m_;
    const Eigen::Vector2d hi = (s.p_a.cwiseMax(s.p_b) - bucket_origin_) / bucket_m_;
    for (int by = static_cast<int>(lo.y()); by <= static_cast<int>(hi.y()); ++by)
      for (int bx = static_cast<int>(lo.x()); bx <= static_cast<int>(hi.x()); ++bx) fn(by * bw_ + bx);
  };
  for (const RoadSegment& s : segments_) for_each_bucket(s, [&](int b) { ++counts[b + 1]; });
  for (size_t i = 1; i < counts.size(); ++i) counts[i] += counts[i - 1];
  bucket_start_ = counts;
  bucket_items_.assign(counts.back(), 0);
  std::vector<int> fill(counts.begin(), counts.end() - 1);
  for (size_t i = 0; i < segments_.size(); ++i)
    for_each_bucket(segments_[i], [&](int b) { bucket_items_[fill[b]++] = static_cast<int>(i); });
}

template <typename CostFn>
SegmentHit RoadNetwork::Search(const Eigen::Vector2d& p, double /*lower_bound_slack*/, CostFn cost) const {
  SegmentHit best;
  if (segments_.empty()) return best;
  const Eigen::Vector2d g = (p - bucket_origin_) / bucket_m_;
  if (!(g.x() >= 0.0 && g.y() >= 0.0 && g.x() < bw_ && g.y() < bh_)) {
    // Off the map: rare, so a linear scan keeps the bucket logic simple and exact.
    for (size_t i = 0; i < segments_.size(); ++i) {
      const SegmentHit h = cost(static_cast<int>(i));
      if (h.metric < best.metric) best = h;
    }
    return best;
  }
  const int cx = static_cast<int>(g.x()), cy = static_cast<int>(g.y());
  for (int k = 0;; ++k) {
    const int x0 = cx - k, x1 = cx + k, y0 = cy - k, y1 = cy + k;
    auto visit = [&](int bx, int by) {
      if (bx < 0 || by < 0 || bx >= bw_ || by >= bh_) return;
      const int b = by * bw_ + bx;
      for (int j = bucket_start_[b]; j < bucket_start_[b + 1]; ++j) {
        const SegmentHit h = cost(bucket_items_[j]);
        if (h.metric < best.metric) best = h;
      }
    };
    for (int bx = x0; bx <= x1; ++bx) {
      visit(bx, y0);
      if (y1 != y0) visit(bx, y1);
    }
    for (int by = y0 + 1; by <= y1 - 1; ++by) {
      visit(x0, by);
      if (x1 != x0) visit(x1, by);
    }
    // Every unvisited bucket lies outside the square of rings 0..k; its points are at least the
    // distance from p to the nearest side of that square that still has buckets beyond it.
    double lb = std::numeric_limits<double>::infinity();
    if (x0 > 0) lb = std::min(lb, p.x() - (bucket_origin_.x() + x0 * bucket_m_));
    if (x1 < bw_ - 1) lb = std::min(lb, bucket_origin_.x() + (x1 + 1) * bucket_m_ - p.x());
    if (y0 > 0) lb = std::min(lb, p.y() - (bucket_origin_.y() + y0 * bucket_m_));
    if (y1 < bh_ - 1) lb = std::min(lb, bucket_origin_.y() + (y1 + 1) * bucket_m_ - p.y());
    if (best.metric <= lb || std::isinf(lb)) break;
  }
  return best;
}

SegmentHit RoadNetwork::NearestSegment(const Eigen::Vector2d& p_map) const {
  return Search(p_map, 0.0, [&](int i) {
    const RoadSegment& s = segments_[i];
    SegmentHit h;
    h.segment = i;
    h.distance_m = PointSegmentDistance(p_map, s.p_a, s.p_b, &h.t);
    h.closest_map = s.p_a + h.t * (s.p_b - s.p_a);
    h.travel_heading_rad = s.heading_rad;
    h.metric = h.distance_m;
    return h;
  });
}

SegmentHit RoadNetwork::NearestSegment(const Eigen::Vector2d& p_map, double heading_rad,
                                       const HeadingMetric& metric) const {
  const double w = metric.weight_m_per_deg * 180.0 / M_PI;  // [m/rad]
  return Search(p_map, 0.0, [&](int i) {
    const RoadSegment& s = segments_[i];
    const Oneway ow = metric.respect_oneway ? ways_[s.way].oneway : Oneway::kNo;
    SegmentHit h;
    h.segment = i;
    h.distance_m = PointSegmentDistance(p_map, s.p_a, s.p_b, &h.t);
    h.closest_map = s.p_a + h.t * (s.p_b - s.p_a);
    const double fwd = WrapAngle(heading_rad - s.heading_rad);
    const double bwd = WrapAngle(heading_rad - s.heading_rad - M_PI);
    const bool use_bwd = ow == Oneway::kBackward || (ow == Oneway::kNo && std::abs(bwd) < std::abs(fwd));
    h.heading_error_rad = use_bwd ? bwd : fwd;
    h.travel_heading_rad = WrapAngle(use_bwd ? s.heading_rad + M_PI : s.heading_rad);
    h.metric = std::hypot(h.distance_m, w * h.heading_error_rad);
    return h;
  });
}

}  // namespace maploc::map
