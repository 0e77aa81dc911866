// The "pathmap" filter factory: loads the map through the map module and builds the Path-Map
// from the OSM road route of the drive (separate file: only executables that register the
// factory link the map module's Path-Map code).
#include <any>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "maploc/common/error.hpp"
#include "maploc/mcl/pathmap/path_map_adapter.hpp"
#include "maploc/mcl/pathmap/pathmap_config.hpp"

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

PathMapConfig ConfigFromContext(const mcl::FilterContext& ctx) {
  if (!ctx.params.has_value()) return PathMapConfig::Seeded(ctx.seed);
  const PathMapConfig* given = std::any_cast<PathMapConfig>(&ctx.params);
  if (!given) throw Error("pathmap filter: FilterContext::params must hold pathmap::PathMapConfig");
  return *given;
}

std::shared_ptr<const map::Map> MapOfContext(const mcl::FilterContext& ctx, const std::string& cache_dir) {
  // By the convention of mcl/filter.hpp: a std::shared_ptr<const maploc::map::Map>.
  if (ctx.shared_map) return std::static_pointer_cast<const map::Map>(ctx.shared_map);
  if (ctx.osm_path.empty()) throw Error("pathmap filter: no map (osm_path is empty)");
  map::MapParams mp;
  if (ctx.has_origin) {
    mp.projection.auto_origin = false;
    mp.projection.origin_lat_deg = ctx.origin_lat_deg;
    mp.projection.origin_lon_deg = ctx.origin_lon_deg;
  }
  return std::make_shared<const map::Map>(map::Map::LoadOrCompile(ctx.osm_path, mp, cache_dir));
}

// The Path-Map of the drive: the OSM route (or the raw track) with the map features attached:
// the extract's OSM point features, or a feature CSV (simulated or surveyed, map::ReadFeatureCsv)
// whose optional width_m column feeds the dimension check.
PathMapData BuildPathMapData(const map::Map& m, const PathMapConfig& c, const std::string& track_path) {
  std::vector<Eigen::Vector2d> track;
  for (const auto& ll : map::ReadTrack(track_path)) track.push_back(m.projection().Forward(ll));
  std::vector<map::MapFeature> features = m.features().features();
  std::vector<double> widths;
  if (!c.features_csv.empty()) {
    features = map::ReadFeatureCsv(c.features_csv, m.projection(), m.params().osm.feature_sigma_m);
    widths = ReadFeatureWidths(c.features_csv, features.size());
  }
  map::PathMap path;
  if (c.path_source == PathSource::kRoute) {
    path = RoutePathMap(m, track, c.route, &features);
  } else {
    path = map::PathMap::FromTrack(track, map::PathMapParams{});
    path.SetFeatures(features);
  }
  PathMapData data = FromMapPathMap(path);
  // SetFeatures keeps the features' order (the ids are the CSV's rows).
  for (size_t i = 0; i < data.features.size() && i < widths.size(); ++i) data.features[i].width_m = widths[i];
  return data;
}

std::unique_ptr<mcl::LocalizationFilter> MakePathMapFilter(const mcl::FilterContext& ctx) {
  const PathMapConfig c = ConfigFromContext(ctx);
  std::string track_path = c.path_track.empty() ? TrackNextToOsm(ctx.osm_path) : c.path_track;
  if (track_path.empty())
    throw Error("pathmap filter: path_track is required (lat/lon CSV or KML of the drive whose OSM road route "
                "becomes the Path-Map); none given and none found next to " + ctx.osm_path);
  const std::shared_ptr<const map::Map> shared = MapOfContext(ctx, c.map_cache_dir);
  PathMapData data = BuildPathMapData(*shared, c, track_path);
  if (c.engine == PathMapEngine::kPose) {
    auto index = std::make_shared<const PathMapIndex>(std::move(data), c.pose.index);
    return std::make_unique<PathMapFilter>(c.pose, index);
  }
  auto index = std::make_shared<const PathMapIndex>(std::move(data), c.window.index);
  return std::make_unique<PathMapWindowFilter>(c.window, index, mcl::FieldFromMap(*shared), shared);
}

}  // namespace

void RegisterPathMapFilter() { mcl::RegisterFilterFactory("pathmap", MakePathMapFilter); }

}  // namespace maploc::pathmap

// The name under which mcl/filter.hpp declares the registration (the evaluator calls it).
namespace maploc::mcl {
void RegisterPathMapFilterFactory();
void RegisterPathMapFilterFactory() { pathmap::RegisterPathMapFilter(); }
}  // namespace maploc::mcl
