#pragma once
// Everything the "pathmap" factory reads (FilterContext::params holds one PathMapConfig): where the
// Path-Map comes from, which engine runs, and that engine's parameters. The mcl node reads it from
// its `pathmap:` section, `maploc eval --param pathmap.K=V` from the same key paths.
#include <string>

#include "maploc/common/params.hpp"
#include "maploc/mcl/pathmap/path_map_adapter.hpp"
#include "maploc/mcl/pathmap/pathmap_filter.hpp"
#include "maploc/mcl/pathmap/pathmap_window_filter.hpp"

namespace maploc::pathmap {

/// window: paper B's landmark likelihood on paper A's trajectory particles (PathMapWindowFilter);
/// pose: the pose-particle Path-Map MCL of eqs. 7-8 (PathMapFilter).
enum class PathMapEngine { kWindow, kPose };
/// route: the OSM road route of the drive (centre-lines); track: the raw track (comparison only).
enum class PathSource { kRoute, kTrack };

inline const params::Choices<PathMapEngine>& PathMapEngineChoices() {
  static const params::Choices<PathMapEngine> c = {{"window", PathMapEngine::kWindow}, {"pose", PathMapEngine::kPose}};
  return c;
}
inline const params::Choices<PathSource>& PathSourceChoices() {
  static const params::Choices<PathSource> c = {{"route", PathSource::kRoute}, {"track", PathSource::kTrack}};
  return c;
}

struct PathMapConfig {
  PathMapEngine engine = PathMapEngine::kWindow;
  std::string path_track;     // lat/lon CSV or KML of the drive; empty: the KITTI track next to the OSM file
  std::string map_cache_dir;  // compiled-map cache (empty: the map module's default)
  PathSource path_source = PathSource::kRoute;
  std::string features_csv;   // map features from this CSV instead of the OSM point features
  RouteParams route;
  PathMapWindowParams window;  // engine window
  PathMapFilterParams pose;    // engine pose

  /// The defaults with both engines' random generators seeded with `seed`.
  static PathMapConfig Seeded(uint64_t seed) {
    PathMapConfig c;
    c.window.road.seed = seed;
    c.pose.mcl.seed = seed;
    return c;
  }

  template <typename A>
  void Serialize(A* a) {
    a->VisitEnum("engine", &engine, PathMapEngineChoices(), "window (default) or pose");
    a->Visit("path_track", &path_track, "", "lat/lon CSV or KML of the drive (empty: found next to the OSM extract)");
    a->Visit("map_cache_dir", &map_cache_dir, "", "compiled-map cache folder (empty: default)");
    a->VisitEnum("path_source", &path_source, PathSourceChoices(), "Path-Map from the OSM route or the raw track");
    a->Visit("features_csv", &features_csv, "", "map features CSV (simulated or surveyed; empty: OSM point features)");
    a->VisitStruct("route", &route, "Path-Map from the OSM road route");
    a->VisitStruct("window", &window, "engine window: paper A's particles with paper B's landmark likelihood");
    a->VisitStruct("pose", &pose, "engine pose: paper B's pose-particle filter");
  }
};

}  // namespace maploc::pathmap
