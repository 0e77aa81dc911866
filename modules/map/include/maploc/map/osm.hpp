#pragma once
// OpenStreetMap extract reading with libosmium (.osm XML, .osm.pbf, .osm.bz2/.gz): drivable
// highway ways with the tags the localisation uses (oneway, lanes, width) and tagged point
// features (trees, lamps, signals, signs, ...). Everything stays in WGS84 here; RoadNetwork
// projects it.
#include <cstdint>
#include <string>
#include <vector>

#include "maploc/map/projection.hpp"

namespace maploc::map {

enum class Oneway : uint8_t {
  kNo,        // two-way: travel along or against the way's node order
  kForward,   // oneway=yes|true|1 (and motorways / roundabouts by OSM default)
  kBackward,  // oneway=-1|reverse: only against the node order
};

/// The highway=* values of algorithms.md §3.1 / the KITTI data README (drivable roads).
std::vector<std::string> DefaultDrivableHighways();
/// True for a highway=* value documented on the OSM wiki (used to reject typos in configs).
bool IsKnownHighwayValue(const std::string& value);

struct OsmParams {
  /// highway=* values kept as roads. Each must be a known OSM highway value.
  std::vector<std::string> drivable_highways = DefaultDrivableHighways();
  /// Point features taken from tagged OSM nodes: "key=value" or "key=*".
  std::vector<std::string> feature_tags = {"natural=tree", "highway=street_lamp",
                                           "highway=street_light", "highway=traffic_signals",
                                           "traffic_sign=*"};
  double lane_width_m = 3.0;           // half-width = lanes * lane_width / 2 without width=* [m]
  double default_half_width_m = 3.0;   // half-width without lanes=* and width=* [m]
  double feature_sigma_m = 2.0;        // std dev of OSM feature positions (isotropic) [m]
  /// The highway values and tag patterns (beyond the ranges of Serialize).
  bool Validate(std::string* error) const;

  template <typename A>
  void Serialize(A* a) {
    a->Visit("drivable_highways", &drivable_highways, "-", "highway=* values kept as roads (known OSM values)");
    a->Visit("feature_tags", &feature_tags, "-", "point features from tagged nodes: 'key=value' or 'key=*'");
    a->Visit("lane_width_m", &lane_width_m, "m", "half-width = lanes * lane_width / 2 without width=*",
             params::Range{0.0, 10.0, true, true});
    a->Visit("default_half_width_m", &default_half_width_m, "m", "half-width without lanes=* and width=*",
             params::Range{0.0, 50.0, true, true});
    a->Visit("feature_sigma_m", &feature_sigma_m, "m", "std dev of OSM feature positions (isotropic)",
             params::Positive());
  }
};

struct OsmWay {
  int64_t osm_id = 0;
  std::string highway;            // highway=* value
  std::string name;               // name=* (may be empty)
  Oneway oneway = Oneway::kNo;
  int lanes = 0;                  // lanes=*, 0 = not tagged
  double width_m = 0.0;           // width=* [m], 0 = not tagged
  double half_width_m = 0.0;      // from width, else lanes, else the default [m]
  std::vector<int64_t> node_ids;  // resolved nodes only, in way order
  std::vector<LatLon> nodes;      // same length as node_ids
};

struct OsmPointFeature {
  int64_t osm_id = 0;
  std::string kind;  // the matching "key=value" (e.g. "highway=street_lamp")
  LatLon ll;
};

struct OsmExtract {
  std::string source_path;
  std::vector<OsmWay> ways;                  // drivable ways with >= 2 resolved nodes
  std::vector<OsmPointFeature> features;
  LatLon min_ll, max_ll;                     // bounding box of all valid nodes of the file
  size_t num_nodes = 0, num_ways = 0;        // everything in the file
  size_t num_missing_node_refs = 0;          // way refs to nodes absent from the extract
};

/// Reads the file. Throws maploc::Error (file, line/field, expectation) for unreadable or
/// malformed files, coordinates out of range, and extracts without any drivable way.
OsmExtract LoadOsm(const std::string& path, const OsmParams& params);

}  // namespace maploc::map
