#include "maploc/map/path_map.hpp"

#include <algorithm>
#include <fstream>
#include <map>
#include <queue>
#include <sstream>

#include <nanoflann.hpp>

#include "maploc/common/error.hpp"

namespace maploc::map {

// ---- track readers ---------------------------------------------------------------------------

std::vector<LatLon> ReadTrackCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the track CSV");
  std::string line;
  if (!std::getline(in, line)) throw Error(path + ": empty file (expected a header with lat_deg,lon_deg)");
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) {
      while (!c.empty() && (c.back() == '\r' || c.back() == ' ')) c.pop_back();
      header.push_back(c);
    }
  }
  const auto lat_it = std::find(header.begin(), header.end(), "lat_deg");
  const auto lon_it = std::find(header.begin(), header.end(), "lon_deg");
  if (lat_it == header.end() || lon_it == header.end())
    throw Error(path + ": line 1: header needs 'lat_deg' and 'lon_deg' columns (got '" + line + "')");
  const size_t lat_col = lat_it - header.begin(), lon_col = lon_it - header.begin();
  std::vector<LatLon> out;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) f.push_back(c);
    if (f.size() <= std::max(lat_col, lon_col))
      throw Error(path + ": line " + std::to_string(line_no) + ": expected " + std::to_string(header.size()) +
                  " columns, got " + std::to_string(f.size()));
    char* e1 = nullptr;
    char* e2 = nullptr;
    const LatLon ll{std::strtod(f[lat_col].c_str(), &e1), std::strtod(f[lon_col].c_str(), &e2)};
    if (e1 == f[lat_col].c_str() || e2 == f[lon_col].c_str())
      throw Error(path + ": line " + std::to_string(line_no) + ": lat_deg/lon_deg are not numbers");
    if (!IsValidLatLon(ll))
      throw Error(path + ": line " + std::to_string(line_no) + ": lat/lon out of range");
    out.push_back(ll);
  }
  if (out.empty()) throw Error(path + ": no fixes after the header");
  return out;
}

std::vector<LatLon> ReadTrackKml(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the KML file");
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string text = buf.str();
  const size_t a = text.find("<coordinates>");
  const size_t b = a == std::string::npos ? a : text.find("</coordinates>", a);
  if (a == std::string::npos || b == std::string::npos)
    throw Error(path + ": no <coordinates>...</coordinates> element (expected a KML LineString)");
  std::stringstream ss(text.substr(a + 13, b - a - 13));
  std::string triple;
  std::vector<LatLon> out;
  while (ss >> triple) {
    double lon, lat;
    if (std::sscanf(triple.c_str(), "%lf,%lf", &lon, &lat) != 2)
      throw Error(path + ": coordinate tuple '" + triple + "' is not lon,lat[,alt]");
    const LatLon ll{lat, lon};
    if (!IsValidLatLon(ll)) throw Error(path + ": coordinate tuple '" + triple + "' out of range");
    out.push_back(ll);
  }
  if (out.empty()) throw Error(path + ": <coordinates> is empty");
  return out;
}

std::vector<LatLon> ReadTrack(const std::string& path) {
  const bool kml = path.size() >= 4 && path.substr(path.size() - 4) == ".kml";
  return kml ? ReadTrackKml(path) : ReadTrackCsv(path);
}

// ---- Path-Map ---------------------------------------------------------------------------------

bool PathMapParams::Validate(std::string* error) const {
  std::ostringstream e;
  if (!(node_spacing_m > 0.01 && node_spacing_m <= 1000.0)) e << "path.node_spacing_m = " << node_spacing_m << " (expected (0.01, 1000] m); ";
  if (!(min_fix_spacing_m >= 0.0)) e << "path.min_fix_spacing_m = " << min_fix_spacing_m << " (expected >= 0 m); ";
  if (!(feature_attach_radius_m >= 0.0)) e << "path.feature_attach_radius_m = " << feature_attach_radius_m << " (expected >= 0 m); ";
  if (!(heading_weight_m_per_deg >= 0.0)) e << "path.heading_weight_m_per_deg = " << heading_weight_m_per_deg << " (expected >= 0); ";
  if (error) *error = e.str();
  return e.str().empty();
}

// 2-D tree on node positions and 4-D tree on (x, y, c cos psi, c sin psi), c = w * 180 / pi.
struct PathMap::Tree {
  template <int D>
  struct Adaptor {
    const std::vector<std::array<double, 4>>* pts;
    size_t kdtree_get_point_count() const { return pts->size(); }
    double kdtree_get_pt(size_t i, size_t d) const { return (*pts)[i][d]; }
    template <class B> bool kdtree_get_bbox(B&) const { return false; }
  };
  using Index2 = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor<2>>, Adaptor<2>, 2>;
  using Index4 = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor<4>>, Adaptor<4>, 4>;
  std::vector<std::array<double, 4>> pts;
  Adaptor<2> a2{&pts};
  Adaptor<4> a4{&pts};
  Index2 index2;
  Index4 index4;
  double c_m_per_rad;
  Tree(std::vector<std::array<double, 4>> p, double c)
      : pts(std::move(p)), index2(2, a2, nanoflann::KDTreeSingleIndexAdaptorParams(10)),
        index4(4, a4, nanoflann::KDTreeSingleIndexAdaptorParams(10)), c_m_per_rad(c) {
    index2.buildIndex();
    index4.buildIndex();
  }
};

PathMap::PathMap() = default;

PathMap PathMap::FromTrack(const std::vector<Eigen::Vector2d>& track_map, const PathMapParams& params) {
  std::string why;
  if (!params.Validate(&why)) throw Error(why);
  std::vector<Eigen::Vector2d> pts;
  for (const Eigen::Vector2d& p : track_map)
    if (pts.empty() || (p - pts.back()).norm() > std::max(params.min_fix_spacing_m, 1e-9)) pts.push_back(p);
  if (pts.size() < 2) throw Error("Path-Map: the track has fewer than 2 distinct points");
  // Resample at constant arc length (linear interpolation between fixes).
  PathMap pm;
  pm.params_ = params;
  double s_total = 0.0;
  std::vector<double> s_fix(pts.size(), 0.0);
  for (size_t i = 1; i < pts.size(); ++i) s_fix[i] = s_fix[i - 1] + (pts[i] - pts[i - 1]).norm();
  s_total = s_fix.back();
  const int n = std::max(2, static_cast<int>(std::floor(s_total / params.node_spacing_m)) + 1);
  size_t j = 0;
  for (int k = 0; k < n; ++k) {
    const double s = k == n - 1 ? s_total : k * params.node_spacing_m;
    while (j + 2 < pts.size() && s_fix[j + 1] < s) ++j;
    const double len = s_fix[j + 1] - s_fix[j];
    const double u = len > 0 ? std::clamp((s - s_fix[j]) / len, 0.0, 1.0) : 0.0;
    PathNode node;
    node.p_map = pts[j] + u * (pts[j + 1] - pts[j]);
    node.s_m = s;
    pm.nodes_.push_back(node);
  }
  // drop a last node that coincides with the previous one (s_total a multiple of the spacing)
  if (pm.nodes_.size() > 2 && (pm.nodes_.back().p_map - pm.nodes_[pm.nodes_.size() - 2].p_map).norm() < 1e-9)
    pm.nodes_.pop_back();
  pm.BuildIndex();
  return pm;
}

PathMap PathMap::FromRoute(const RoadNetwork& network, const Eigen::Vector2d& start_map,
                           const Eigen::Vector2d& goal_map, const PathMapParams& params, bool respect_oneway) {
  if (network.empty()) throw Error("Path-Map route: the road network is empty");
  auto nearest_node = [&](const Eigen::Vector2d& p) {
    const SegmentHit h = network.NearestSegment(p);
    const RoadSegment& s = network.segments()[h.segment];
    return h.t < 0.5 ? s.node_a : s.node_b;
  };
  const int src = nearest_node(start_map), dst = nearest_node(goal_map);
  const size_t n = network.nodes().size();
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  std::vector<int> prev(n, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  dist[src] = 0.0;
  open.push({0.0, src});
  while (!open.empty()) {
    const auto [d, u] = open.top();
    open.pop();
    if (d > dist[u]) continue;
    if (u == dst) break;
    for (int si : network.SegmentsAtNode(u)) {
      const RoadSegment& s = network.segments()[si];
      const Oneway ow = respect_oneway ? network.ways()[s.way].oneway : Oneway::kNo;
      int v = -1;
      if (s.node_a == u && ow != Oneway::kBackward) v = s.node_b;
      if (s.node_b == u && ow != Oneway::kForward) v = s.node_a;
      if (v < 0) continue;
      const double nd = d + s.length_m;
      if (nd < dist[v]) {
        dist[v] = nd;
        prev[v] = u;
        open.push({nd, v});
      }
    }
  }
  if (!std::isfinite(dist[dst]))
    throw Error("Path-Map route: the goal is not reachable from the start through the road graph" +
                std::string(respect_oneway ? " (oneway tags respected)" : ""));
  std::vector<Eigen::Vector2d> poly;
  for (int v = dst; v >= 0; v = prev[v]) poly.push_back(network.nodes()[v].p_map);
  std::reverse(poly.begin(), poly.end());
  if (poly.size() < 2) throw Error("Path-Map route: start and goal map to the same road node");
  return FromTrack(poly, params);
}

void PathMap::BuildIndex() {
  max_segment_m_ = 0.0;
  for (size_t i = 0; i + 1 < nodes_.size(); ++i) {
    const Eigen::Vector2d d = nodes_[i + 1].p_map - nodes_[i].p_map;
    nodes_[i].heading_rad = std::atan2(d.y(), d.x());
    max_segment_m_ = std::max(max_segment_m_, d.norm());
  }
  if (nodes_.size() >= 2) nodes_.back().heading_rad = nodes_[nodes_.size() - 2].heading_rad;
  const double c = params_.heading_weight_m_per_deg * 180.0 / M_PI;
  std::vector<std::array<double, 4>> pts;
  for (const PathNode& n : nodes_)
    pts.push_back({n.p_map.x(), n.p_map.y(), c * std::cos(n.heading_rad), c * std::sin(n.heading_rad)});
  tree_ = std::make_shared<const Tree>(std::move(pts), c);
}

void PathMap::SetFeatures(std::vector<MapFeature> features) {
  for (PathNode& n : nodes_) n.features.clear();
  for (size_t i = 0; i < features.size(); ++i) {
    MapFeature& f = features[i];
    f.path_node = -1;
    if (nodes_.empty()) continue;
    size_t idx = 0;
    double d2 = 0.0;
    const double q[2] = {f.p_map.x(), f.p_map.y()};
    nanoflann::KNNResultSet<double, uint32_t> rs(1);
    uint32_t idx32 = 0;
    rs.init(&idx32, &d2);
    tree_->index2.findNeighbors(rs, q, nanoflann::SearchParams());
    idx = idx32;
    if (std::sqrt(d2) <= params_.feature_attach_radius_m) {
      f.path_node = static_cast<int>(idx);
      nodes_[idx].features.push_back(static_cast<int>(i));
    }
  }
  features_ = FeatureIndex(std::move(features));
}

PathSegmentHit PathMap::Evaluate(int segment, const Eigen::Vector2d& p, double heading_rad, bool use_heading,
                                 double weight_m_per_deg) const {
  const PathNode& a = nodes_[segment];
  const PathNode& b = nodes_[segment + 1];
  PathSegmentHit h;
  h.segment = segment;
  h.distance_m = PointSegmentDistance(p, a.p_map, b.p_map, &h.t);
  h.closest_map = a.p_map + h.t * (b.p_map - a.p_map);
  h.s_m = a.s_m + h.t * (b.s_m - a.s_m);
  const Eigen::Vector2d dir(std::cos(a.heading_rad), std::sin(a.heading_rad));
  const Eigen::Vector2d r = p - a.p_map;
  h.signed_offset_m = dir.x() * r.y() - dir.y() * r.x();
  h.heading_error_rad = use_heading ? WrapAngle(heading_rad - a.heading_rad) : 0.0;
  h.metric = std::hypot(h.distance_m, weight_m_per_deg * h.heading_error_rad * 180.0 / M_PI);
  return h;
}

PathSegmentHit PathMap::NearestSegment(const Eigen::Vector2d& p_map) const {
  PathSegmentHit best;
  if (nodes_.size() < 2) return best;
  // nearest node, then every node within (its distance + longest segment): exact, since the
  // clamped closest point of a segment within d of p has an endpoint within d + length.
  const double q[2] = {p_map.x(), p_map.y()};
  uint32_t idx = 0;
  double d2 = 0.0;
  nanoflann::KNNResultSet<double, uint32_t> rs(1);
  rs.init(&idx, &d2);
  tree_->index2.findNeighbors(rs, q, nanoflann::SearchParams());
  const double r = std::sqrt(d2) + max_segment_m_ + 1e-9;
  std::vector<std::pair<uint32_t, double>> m;
  tree_->index2.radiusSearch(q, r * r, m, nanoflann::SearchParams(32, 0.0f, false));
  best.metric = std::numeric_limits<double>::infinity();
  for (const auto& [i, unused] : m) {
    (void)unused;
    for (int s : {static_cast<int>(i) - 1, static_cast<int>(i)}) {
      if (s < 0 || s + 1 >= static_cast<int>(nodes_.size())) continue;
      const PathSegmentHit h = Evaluate(s, p_map, 0.0, false, 0.0);
      if (h.metric < best.metric) best = h;
    }
  }
  return best;
}

PathSegmentHit PathMap::NearestSegment(const SE2& T_map_query) const {
  PathSegmentHit best;
  if (nodes_.size() < 2) return best;
  const Eigen::Vector2d p(T_map_query.x, T_map_query.y);
  const double c = tree_->c_m_per_rad;
  const double q[4] = {p.x(), p.y(), c * std::cos(T_map_query.theta), c * std::sin(T_map_query.theta)};
  // Candidate: nearest node in 4-D; its segment's metric m0 bounds the answer. Any segment with
  // metric < m0 has its first node within 4-D distance m0 + longest segment (chord <= arc and
  // |p - node| <= distance to segment + segment length), so a radius search finds them all.
  uint32_t idx = 0;
  double d2 = 0.0;
  nanoflann::KNNResultSet<double, uint32_t> rs(1);
  rs.init(&idx, &d2);
  tree_->index4.findNeighbors(rs, q, nanoflann::SearchParams());
  const int s0 = std::min<int>(idx, static_cast<int>(nodes_.size()) - 2);
  const double w = params_.heading_weight_m_per_deg;
  best = Evaluate(s0, p, T_map_query.theta, true, w);
  const double r = best.metric + max_segment_m_ + 1e-9;
  std::vector<std::pair<uint32_t, double>> m;
  tree_->index4.radiusSearch(q, r * r, m, nanoflann::SearchParams(32, 0.0f, false));
  for (const auto& [i, unused] : m) {
    (void)unused;
    const int s = std::min<int>(i, static_cast<int>(nodes_.size()) - 2);
    const PathSegmentHit h = Evaluate(s, p, T_map_query.theta, true, w);
    if (h.metric < best.metric) best = h;
  }
  return best;
}

}  // namespace maploc::map
