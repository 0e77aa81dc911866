#include "maploc/mcl/pathmap/path_map_adapter.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "maploc/common/error.hpp"

namespace maploc::pathmap {

int8_t ClassFromKind(const std::string& kind) {
  // landmark_obs_t: 1 tree, 2 pole, 3 sign, 4 traffic light, 0 unknown.
  auto has = [&](const char* s) { return kind.find(s) != std::string::npos; };
  if (has("tree")) return 1;
  if (has("traffic_signals") || has("traffic_light")) return 4;
  if (has("sign") || has("give_way") || has("stop")) return 3;
  if (has("lamp") || has("street_light") || has("pole") || has("bollard")) return 2;
  return 0;
}

PathMapData FromMapPathMap(const map::PathMap& path) {
  PathMapData d;
  const auto& nodes = path.nodes();
  d.nodes.reserve(nodes.size());
  for (size_t i = 0; i < nodes.size(); ++i)
    d.nodes.push_back({nodes[i].p_map.x(), nodes[i].p_map.y(), nodes[i].heading_rad,
                       i + 1 < nodes.size() ? static_cast<int32_t>(i + 1) : -1});
  const auto& features = path.features().features();
  d.features.reserve(features.size());
  for (const auto& f : features) {
    MapFeature m = f;
    m.class_id = ClassFromKind(f.kind);
    m.width_m = -1.0;  // OSM point features carry no dimension
    d.features.push_back(m);
  }
  // node_features stays EMPTY on purpose: map::PathMap attaches each feature to its single
  // nearest node, so with 1 m node spacing almost every node "owns" 0 features, and the
  // association limit of paper B (at most the node's feature count) would then discard nearly
  // every landmark. Paper B's node owns the features observable from it: PathMapIndex counts
  // those within PathIndexParams::node_feature_radius_m (the sensor range) when this is empty.
  return d;
}

std::vector<Eigen::Vector2d> SnapTrackToRoads(const map::RoadNetwork& roads,
                                              const std::vector<Eigen::Vector2d>& track,
                                              const RouteParams& p, size_t* num_dropped) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(track.size());
  size_t dropped = 0;
  map::HeadingMetric metric;
  metric.respect_oneway = true;
  for (size_t i = 0; i < track.size(); ++i) {
    // Heading from the fixes about heading_baseline_m before and after (a standing car's fixes
    // give no direction: use the distance-only match then).
    size_t a = i, b = i;
    while (a > 0 && (track[i] - track[a]).norm() < 0.5 * p.heading_baseline_m) --a;
    while (b + 1 < track.size() && (track[b] - track[i]).norm() < 0.5 * p.heading_baseline_m) ++b;
    const Eigen::Vector2d d = track[b] - track[a];
    const map::SegmentHit hit = d.norm() > 1.0
                                    ? roads.NearestSegment(track[i], std::atan2(d.y(), d.x()), metric)
                                    : roads.NearestSegment(track[i]);
    if (!hit.valid() || !(hit.distance_m <= p.max_snap_m)) {
      ++dropped;
      continue;
    }
    // Right-hand traffic: on a two-way road the route follows the right lane, lane_offset_m to
    // the right of the centre-line in the direction of travel (oneway roads: the centre-line).
    Eigen::Vector2d q = hit.closest_map;
    const map::RoadWay& way = roads.ways()[roads.segments()[hit.segment].way];
    if (p.lane_offset_m > 0.0 && way.oneway == map::Oneway::kNo && d.norm() > 1.0) {
      const double h = hit.travel_heading_rad;
      q += p.lane_offset_m * Eigen::Vector2d(std::sin(h), -std::cos(h));
    }
    out.push_back(q);
  }
  if (num_dropped) *num_dropped = dropped;
  return out;
}

map::PathMap RoutePathMap(const map::Map& m, const std::vector<Eigen::Vector2d>& track, const RouteParams& p,
                          const std::vector<map::MapFeature>* features) {
  size_t dropped = 0;
  const std::vector<Eigen::Vector2d> snapped = SnapTrackToRoads(m.roads(), track, p, &dropped);
  if (snapped.size() < 2)
    throw Error("pathmap route: only " + std::to_string(snapped.size()) + " of " + std::to_string(track.size()) +
                " track fixes lie within " + std::to_string(p.max_snap_m) + " m of a road of " + m.source_path());
  map::PathMapParams pp;
  pp.node_spacing_m = p.node_spacing_m;
  pp.feature_attach_radius_m = p.feature_attach_radius_m;
  map::PathMap path = map::PathMap::FromTrack(snapped, pp);
  path.SetFeatures(features ? *features : m.features().features());
  return path;
}

std::vector<double> ReadFeatureWidths(const std::string& path, size_t expected_rows) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the feature CSV");
  std::string line;
  if (!std::getline(in, line)) return {};
  auto split = [](const std::string& l) {
    std::vector<std::string> f;
    std::stringstream ss(l);
    std::string c;
    while (std::getline(ss, c, ',')) {
      while (!c.empty() && (c.back() == ' ' || c.back() == '\r')) c.pop_back();
      while (!c.empty() && c.front() == ' ') c.erase(c.begin());
      f.push_back(c);
    }
    return f;
  };
  const std::vector<std::string> header = split(line);
  int col = -1;
  for (size_t i = 0; i < header.size(); ++i)
    if (header[i] == "width_m") col = static_cast<int>(i);
  if (col < 0) return {};
  std::vector<double> out;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> f = split(line);
    double w = -1.0;
    if (col < static_cast<int>(f.size()) && !f[col].empty()) {
      char* end = nullptr;
      w = std::strtod(f[col].c_str(), &end);
      if (*end != '\0' || !std::isfinite(w))
        throw Error(path + ": line " + std::to_string(line_no) + ": column 'width_m' = '" + f[col] + "' is not a number");
    }
    out.push_back(w);
  }
  if (out.size() != expected_rows)
    throw Error(path + ": " + std::to_string(out.size()) + " width_m rows but " + std::to_string(expected_rows) + " features");
  return out;
}

}  // namespace maploc::pathmap
