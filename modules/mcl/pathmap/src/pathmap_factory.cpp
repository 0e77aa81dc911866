// The "pathmap" filter factory: loads the map through the map module and builds the Path-Map
// from the OSM road route of the drive (separate file: only executables that register the
// factory link the map module's Path-Map code).
#include <memory>
#include <string>
#include <vector>

#include "maploc/common/error.hpp"
#include "maploc/mcl/pathmap/path_map_adapter.hpp"
#include "maploc/mcl/pathmap/pathmap_filter.hpp"

namespace maploc::pathmap {

void RegisterPathMapFilter() {
  mcl::RegisterFilterFactory("pathmap", [](const mcl::FilterContext& ctx) -> std::unique_ptr<mcl::LocalizationFilter> {
    PathMapFilterParams params;
    params.mcl.seed = ctx.seed;
    std::string track_path, cache_dir, source = "route";
    for (const auto& kv : ctx.params) {
      if (kv.first == "path_track") track_path = kv.second;
      else if (kv.first == "map_cache_dir") cache_dir = kv.second;
      else if (kv.first == "path_source") source = kv.second;
      else params.Set(kv.first, kv.second);
    }
    if (track_path.empty())
      throw Error("pathmap filter: params[\"path_track\"] is required (lat/lon CSV or KML of the drive whose OSM "
                  "road route becomes the Path-Map)");
    if (source != "route" && source != "track")
      throw Error("pathmap filter: path_source '" + source + "' (expected route or track)");
    map::MapParams mp;
    if (ctx.has_origin) {
      mp.projection.auto_origin = false;
      mp.projection.origin_lat_deg = ctx.origin_lat_deg;
      mp.projection.origin_lon_deg = ctx.origin_lon_deg;
    }
    const map::Map m = map::Map::LoadOrCompile(ctx.osm_path, mp, cache_dir);
    std::vector<Eigen::Vector2d> track;
    for (const auto& ll : map::ReadTrack(track_path)) track.push_back(m.projection().Forward(ll));
    map::PathMap path;
    if (source == "route") {
      path = RoutePathMap(m, track, RouteParams{});
    } else {
      path = map::PathMap::FromTrack(track, map::PathMapParams{});
      path.SetFeatures(m.features().features());
    }
    auto index = std::make_shared<const PathMapIndex>(FromMapPathMap(path), params.index);
    return std::make_unique<PathMapFilter>(params, index);
  });
}

}  // namespace maploc::pathmap
