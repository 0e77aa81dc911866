// The "pathmap" filter factory: loads the map through the map module and builds the Path-Map
// from the OSM road route of the drive (separate file: only executables that register the
// factory link the map module's Path-Map code).
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "maploc/common/error.hpp"
#include "maploc/mcl/pathmap/path_map_adapter.hpp"
#include "maploc/mcl/pathmap/pathmap_filter.hpp"
#include "maploc/mcl/pathmap/pathmap_window_filter.hpp"

namespace maploc::pathmap {
namespace {

// The layout of ../shared/data: <dir>/osm/kitti_XX.osm next to <dir>/gps_per_odometry_frame/XX.csv.
std::string TrackNextToOsm(const std::string& osm_path) {
  const std::filesystem::path osm(osm_path);
  const std::string stem = osm.stem().string();
  if (stem.rfind("kitti_", 0) != 0) return "";
  const std::filesystem::path csv = osm.parent_path().parent_path() / "gps_per_odometry_frame" / (stem.substr(6) + ".csv");
  return std::filesystem::exists(csv) ? csv.string() : "";
}

}  // namespace

void RegisterPathMapFilter() {
  mcl::RegisterFilterFactory("pathmap", [](const mcl::FilterContext& ctx) -> std::unique_ptr<mcl::LocalizationFilter> {
    // engine=window (default): paper B's landmark likelihood on paper A's trajectory particles
    // (pathmap_window_filter.hpp); engine=pose: the pose-particle Path-Map MCL (eqs. 7-8).
    std::string engine = "window";
    if (auto it = ctx.params.find("engine"); it != ctx.params.end()) engine = it->second;
    if (engine != "window" && engine != "pose")
      throw Error("pathmap filter: engine '" + engine + "' (expected window or pose)");
    PathMapFilterParams params;
    params.mcl.seed = ctx.seed;
    PathMapWindowParams wparams;
    wparams.road.seed = ctx.seed;
    std::string track_path, cache_dir, source = "route", features_csv;
    RouteParams route;
    std::map<std::string, std::string> window_overrides;
    for (const auto& kv : ctx.params) {
      if (kv.first == "engine") continue;
      if (kv.first == "path_track") track_path = kv.second;
      else if (kv.first == "map_cache_dir") cache_dir = kv.second;
      else if (kv.first == "path_source") source = kv.second;
      else if (kv.first == "features_csv") features_csv = kv.second;  // replaces the OSM point features
      else if (kv.first == "lane_offset_m") {
        try {
          route.lane_offset_m = std::stod(kv.second);
        } catch (const std::exception&) {
          throw Error("pathmap parameter lane_offset_m: '" + kv.second + "' is not a number");
        }
      }
      else if (engine == "pose") params.Set(kv.first, kv.second);
      else window_overrides[kv.first] = kv.second;
    }
    wparams.Apply(window_overrides);
    if (track_path.empty()) track_path = TrackNextToOsm(ctx.osm_path);
    if (track_path.empty())
      throw Error("pathmap filter: params[\"path_track\"] is required (lat/lon CSV or KML of the drive whose OSM "
                  "road route becomes the Path-Map); none given and none found next to " + ctx.osm_path);
    if (source != "route" && source != "track")
      throw Error("pathmap filter: path_source '" + source + "' (expected route or track)");
    std::shared_ptr<const map::Map> shared;
    if (ctx.shared_map) {
      // By the convention of mcl/filter.hpp: a std::shared_ptr<const maploc::map::Map>.
      shared = std::static_pointer_cast<const map::Map>(ctx.shared_map);
    } else {
      if (ctx.osm_path.empty()) throw Error("pathmap filter: no map (osm_path is empty)");
      map::MapParams mp;
      if (ctx.has_origin) {
        mp.projection.auto_origin = false;
        mp.projection.origin_lat_deg = ctx.origin_lat_deg;
        mp.projection.origin_lon_deg = ctx.origin_lon_deg;
      }
      shared = std::make_shared<const map::Map>(map::Map::LoadOrCompile(ctx.osm_path, mp, cache_dir));
    }
    const map::Map& m = *shared;
    std::vector<Eigen::Vector2d> track;
    for (const auto& ll : map::ReadTrack(track_path)) track.push_back(m.projection().Forward(ll));
    // Map features: the extract's OSM point features, or a feature CSV (simulated or surveyed,
    // map::ReadFeatureCsv) whose optional width_m column feeds the dimension check.
    std::vector<map::MapFeature> features = m.features().features();
    std::vector<double> widths;
    if (!features_csv.empty()) {
      features = map::ReadFeatureCsv(features_csv, m.projection(), m.params().osm.feature_sigma_m);
      widths = ReadFeatureWidths(features_csv, features.size());
    }
    map::PathMap path;
    if (source == "route") {
      path = RoutePathMap(m, track, route, &features);
    } else {
      path = map::PathMap::FromTrack(track, map::PathMapParams{});
      path.SetFeatures(features);
    }
    PathMapData data = FromMapPathMap(path);
    if (!widths.empty()) {
      // SetFeatures keeps the features' order (the ids are the CSV's rows).
      for (size_t i = 0; i < data.features.size() && i < widths.size(); ++i) data.features[i].width_m = widths[i];
    }
    if (engine == "pose") {
      auto index = std::make_shared<const PathMapIndex>(std::move(data), params.index);
      return std::make_unique<PathMapFilter>(params, index);
    }
    auto index = std::make_shared<const PathMapIndex>(std::move(data), wparams.index);
    return std::make_unique<PathMapWindowFilter>(wparams, index, mcl::FieldFromMap(m), shared);
  });
}

}  // namespace maploc::pathmap

// The name under which mcl/filter.hpp declares the registration (the evaluator calls it).
namespace maploc::mcl {
void RegisterPathMapFilterFactory();
void RegisterPathMapFilterFactory() { pathmap::RegisterPathMapFilter(); }
}  // namespace maploc::mcl
