#pragma once
// maploc digital map (DESIGN §6): OpenStreetMap roads, road distance map, Path-Map with
// sparse features. Library only (no LCM, no threads); the mcl and graph nodes load it.
//
// FRAMES AND UNITS. Everything is in the map frame: planar, x east, y north [m], origin at the
// projection's origin (Projection: local Cartesian ENU by default, or UTM minus the origin's
// easting/northing). Headings are CCW from east (+x) [rad]. Covariances [m^2].
//
// API IN ONE SCREEN
//   MapParams params;                                   // or runtime::ReadParams(section, &params)
//   Map map = Map::Compile("kitti_00.osm", params);     // OSM -> roads -> raster (+ features)
//   Map map = Map::LoadOrCompile(osm, params, cache);   // binary cache keyed by hash(file, params)
//   const Projection& proj = map.projection();          // proj.Forward({lat, lon}) -> p_map
//   const RoadNetwork& roads = map.roads();             // nodes(), ways(), segments()
//   roads.NearestSegment(p_map)                         // exact centre-line distance + tangent
//   roads.NearestSegment(p_map, heading_rad, HeadingMetric{})  // paper B metric, oneway-aware
//   const DistanceMap& dt = map.distance();             // inline bilinear, ~3-5 ns per look-up
//   dt.Distance(x, y); dt.Distance(x, y, &ddx, &ddy);  // [m], gradient [m/m]
//   dt.SegmentAt(x, y); dt.TangentAt(x, y);            // road segment id / unit tangent per cell
//   map.features().WithinRadius(p_map, r)               // OSM point features, nanoflann kd-tree
//   PathMap path = PathMap::FromTrack(track_map, PathMapParams{});   // or FromRoute(roads, a, b)
//   path.SetFeatures(map.features().features());        // attach features to path nodes
//   path.NearestSegment(SE2(x, y, heading))             // heading-aware nearest path segment
//
//   PathMap::FromTrackFile("00.csv", map.projection(), PathMapParams{})  // GNSS CSV / KML
//   ReadFeatureCsv("poles.csv", map.projection(), sigma_m)  // surveyed features + covariances
//
// THREADS. Everything is immutable after construction; all const queries are safe to call from
// several threads at once. Copying a Map copies its raster (8 bytes per cell): hold it by const
// reference or std::shared_ptr<const Map>; kd-trees are shared between copies.
//
// ERRORS. Compile/Load throw maploc::Error with the file, the field and what was
// expected. Look-ups never throw (out-of-grid distances are extrapolated, see DistanceMap).
#include <cstdint>
#include <string>

#include "maploc/map/distance_map.hpp"
#include "maploc/map/features.hpp"
#include "maploc/map/osm.hpp"
#include "maploc/map/path_map.hpp"
#include "maploc/map/projection.hpp"
#include "maploc/map/road_network.hpp"

namespace maploc::map {

struct MapParams {
  ProjectionParams projection;
  OsmParams osm;
  RasterParams raster;
  bool Validate(std::string* error) const;
  /// Stable 64-bit hash of every field (part of the cache key).
  uint64_t Hash() const;

  /// Read from YAML (sections `projection`, `osm`, `raster`) by runtime::ReadParams.
  template <typename A>
  void Serialize(A* a) {
    a->VisitStruct("projection", &projection, "WGS84 -> map frame");
    a->VisitStruct("osm", &osm, "what the OSM extract contributes");
    a->VisitStruct("raster", &raster, "the road distance map");
  }
};

struct CompileStats {
  double load_ms = 0, network_ms = 0, raster_ms = 0, total_ms = 0;
  bool from_cache = false;
  std::string cache_path;
};

class Map {
 public:
  Map() = default;
  /// OSM file -> everything. Throws maploc::Error.
  static Map Compile(const std::string& osm_path, const MapParams& params);
  /// Uses `<cache_dir>/<stem>-<key>.maploc-map` when present and valid (key = FNV-1a of the file
  /// bytes and params.Hash()), else compiles and writes it. cache_dir "" = next to nothing, i.e.
  /// no caching.
  static Map LoadOrCompile(const std::string& osm_path, const MapParams& params,
                           const std::string& cache_dir);

  /// Binary cache I/O (throws maploc::Error on a corrupt or foreign file).
  void Save(const std::string& path) const;
  static Map LoadCache(const std::string& path);
  /// The cache key of an OSM file with these params.
  static uint64_t CacheKey(const std::string& osm_path, const MapParams& params);

  const MapParams& params() const { return params_; }
  const Projection& projection() const { return projection_; }
  const RoadNetwork& roads() const { return roads_; }
  const DistanceMap& distance() const { return distance_; }
  const FeatureIndex& features() const { return features_; }
  const std::string& source_path() const { return source_path_; }
  uint64_t source_key() const { return source_key_; }
  const CompileStats& stats() const { return stats_; }
  /// Extract statistics (from the compile; zeros after LoadCache).
  size_t num_osm_nodes() const { return num_osm_nodes_; }
  size_t num_osm_ways() const { return num_osm_ways_; }

 private:
  MapParams params_;
  Projection projection_;
  RoadNetwork roads_;
  DistanceMap distance_;
  FeatureIndex features_;
  std::string source_path_;
  uint64_t source_key_ = 0;
  size_t num_osm_nodes_ = 0, num_osm_ways_ = 0;
  CompileStats stats_;
};

}  // namespace maploc::map
