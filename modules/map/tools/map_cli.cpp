// `maploc map compile|info|gps-check` (render: map_render.cpp, bench: map_bench.cpp).
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "cli_common.hpp"
#include "maploc/common/data_dir.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/time.hpp"
#include "maploc/map/map.hpp"
#include "maploc/runtime/cli.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/common/build_paths.hpp"

namespace maploc::map::cli_detail {

void AddMapOptions(CLI::App* app, MapOptions* o) {
  app->add_option("--config", o->config, "Map parameters YAML (keys projection/osm/raster; unknown keys are errors)");
  app->add_option("--drivable", o->drivable, "Comma-separated drivable highway=* values (overrides the config)");
  app->add_option("--projection", o->projection, "local_cartesian | utm (overrides the config)");
  app->add_option("--resolution", o->resolution_m, "Raster cell size [m] (overrides the config)");
}

MapParams ReadMapParamsFile(const std::string& yaml_path) {
  const runtime::ConfigNode root = runtime::ConfigNode::LoadFile(yaml_path);
  MapParams p;
  runtime::ReadParams(root, &p);
  root.CheckAllUsed();
  std::string why;
  if (!p.Validate(&why)) throw Error(yaml_path + ": " + why);
  return p;
}

MapParams ParamsFrom(const MapOptions& o) {
  MapParams p = o.config.empty() ? MapParams{} : ReadMapParamsFile(o.config);
  if (!o.drivable.empty()) {
    p.osm.drivable_highways.clear();
    std::stringstream ss(o.drivable);
    std::string item;
    while (std::getline(ss, item, ','))
      if (!item.empty()) p.osm.drivable_highways.push_back(item);
  }
  if (!o.projection.empty()) p.projection.kind = ParseProjectionKind(o.projection);
  if (o.resolution_m > 0.0) p.raster.resolution_m = o.resolution_m;
  std::string why;
  if (!p.Validate(&why)) throw Error("map parameters: " + why);
  return p;
}

std::string DefaultDataPath(const std::string& rel) { return DefaultDataDir(MAPLOC_SOURCE_DIR, rel); }

namespace {

bool FileExists(const std::string& p) { return std::fopen(p.c_str(), "rb") != nullptr; }

// Independent GPS -> nearest drivable centre-line distances from the data README
// (../shared/data/kitti_gps_osm_karlsruhe/README.md, "OSM extracts" table).
struct Reference { const char* seq; double mean_m, p95_m, max_m; };
constexpr Reference kReadme[] = {
    {"00", 0.78, 1.97, 3.76}, {"01", 1.23, 4.04, 5.58}, {"02", 0.97, 2.26, 4.76}, {"04", 3.83, 4.27, 4.39},
    {"05", 0.83, 1.80, 3.73}, {"06", 1.01, 2.82, 8.56}, {"07", 0.53, 1.39, 3.34}, {"08", 1.06, 2.54, 4.58},
    {"09", 1.35, 2.98, 8.02}, {"10", 0.97, 2.20, 4.22}};

struct GpsStats {
  size_t n = 0;
  double mean_m = 0, p50_m = 0, p95_m = 0, max_m = 0;
  double raster_max_abs_diff_m = 0;  // bilinear raster vs exact, same fixes
  std::vector<double> d;
};

GpsStats CheckGps(const Map& map, const std::vector<LatLon>& fixes) {
  GpsStats s;
  double raster_diff = 0.0;
  for (const LatLon& ll : fixes) {
    const Eigen::Vector2d p = map.projection().Forward(ll);
    const double d = map.roads().NearestSegment(p).distance_m;
    s.d.push_back(d);
    raster_diff = std::max(raster_diff, std::abs(map.distance().Distance(p.x(), p.y()) - d));
  }
  s.n = s.d.size();
  double sum = 0.0;
  for (double d : s.d) sum += d;
  s.mean_m = s.n ? sum / s.n : 0.0;
  s.p50_m = Percentile(s.d, 50);
  s.p95_m = Percentile(s.d, 95);
  s.max_m = Percentile(s.d, 100);
  s.raster_max_abs_diff_m = raster_diff;
  return s;
}

void RegisterGpsCheck(CLI::App* map_cmd, int* exit_code) {
  auto* cmd = map_cmd->add_subcommand(
      "gps-check",
      "Distance of every GPS fix to the nearest drivable road centre-line (mean / p95 / max)\n"
      "Example: maploc map gps-check --osm ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_00.osm "
      "--gps ../shared/data/kitti_gps_osm_karlsruhe/gps_per_odometry_frame/00.csv\n"
      "Example: maploc map gps-check --seq all   (every sequence of the data set vs its README)");
  auto o = std::make_shared<MapOptions>();
  auto osm = std::make_shared<std::string>();
  auto gps = std::make_shared<std::string>();
  auto seq = std::make_shared<std::string>();
  auto data = std::make_shared<std::string>(DefaultDataPath("kitti_gps_osm_karlsruhe"));
  cmd->add_option("--osm", *osm, "OSM extract (.osm / .osm.pbf)");
  cmd->add_option("--gps", *gps, "GPS fixes: CSV with lat_deg,lon_deg columns or KML LineString");
  cmd->add_option("--seq", *seq, "Instead of --osm/--gps: sequence id (00, 05, ...) or 'all' from --data");
  cmd->add_option("--data", *data, "kitti_gps_osm_karlsruhe folder (default <project>/../shared/data/...)");
  AddMapOptions(cmd, o.get());
  cmd->callback([=] {
    const MapParams params = ParamsFrom(*o);
    struct Job { std::string seq, osm, gps; const Reference* ref; };
    std::vector<Job> jobs;
    if (!osm->empty() || !gps->empty()) {
      if (osm->empty() || gps->empty()) throw Error("give both --osm and --gps (or --seq)");
      jobs.push_back({"", *osm, *gps, nullptr});
    } else {
      if (seq->empty()) throw Error("give --osm FILE --gps CSV, or --seq ID|all");
      if (!FileExists(*data + "/README.md"))
        throw Error("data set not found at " + *data + " (expected kitti_gps_osm_karlsruhe with README.md; set --data)");
      for (const Reference& r : kReadme) {
        if (*seq != "all" && *seq != r.seq) continue;
        const std::string g = *data + "/gps_per_odometry_frame/" + r.seq + ".csv";
        const std::string m = *data + "/osm/kitti_" + std::string(r.seq) + ".osm";
        if (!FileExists(g) || !FileExists(m)) {
          if (*seq != "all") throw Error("sequence " + *seq + ": missing " + (FileExists(g) ? m : g));
          std::printf("seq %s: not in this copy of the data, skipped\n", r.seq);
          continue;
        }
        jobs.push_back({r.seq, m, g, &r});
      }
      if (jobs.empty()) throw Error("no sequence '" + *seq + "' in " + *data);
    }
    std::vector<std::string> rows;
    std::vector<double> pooled;
    double worst_diff = 0.0;
    bool all_ref = true;
    GpsStats last;
    std::vector<std::string> lines;
    for (const Job& j : jobs) {
      const Map map = Map::Compile(j.osm, params);
      const GpsStats s = CheckGps(map, ReadTrack(j.gps));
      last = s;
      pooled.insert(pooled.end(), s.d.begin(), s.d.end());
      JsonObject row;
      row.Add("seq", j.seq).Add("fixes", static_cast<long long>(s.n)).Add("mean_m", s.mean_m)
          .Add("p95_m", s.p95_m).Add("max_m", s.max_m).Add("raster_max_abs_diff_m", s.raster_max_abs_diff_m);
      char ref[64] = "-";
      double diff = 0.0;
      if (j.ref) {
        diff = std::max({std::abs(s.mean_m - j.ref->mean_m), std::abs(s.p95_m - j.ref->p95_m),
                         std::abs(s.max_m - j.ref->max_m)});
        worst_diff = std::max(worst_diff, diff);
        std::snprintf(ref, sizeof ref, "%.2f/%.2f/%.2f", j.ref->mean_m, j.ref->p95_m, j.ref->max_m);
        row.Add("readme_mean_m", j.ref->mean_m).Add("readme_p95_m", j.ref->p95_m).Add("readme_max_m", j.ref->max_m)
            .Add("max_abs_diff_m", diff);
      } else {
        all_ref = false;
      }
      char buf[256];
      std::snprintf(buf, sizeof buf, "%-4s %6zu %8.3f %8.3f %8.3f %8.3f | %-18s %8.3f %9.3f\n", j.seq.empty() ? "-" : j.seq.c_str(), s.n,
                    s.mean_m, s.p50_m, s.p95_m, s.max_m, ref, diff, s.raster_max_abs_diff_m);
      lines.push_back(buf);
      rows.push_back(row.Str());
    }
    std::printf("%-4s %6s %8s %8s %8s %8s | %-18s %8s %9s\n", "seq", "fixes", "mean_m", "p50_m", "p95_m", "max_m",
                "README mean/p95/max", "max|d|", "raster_d");
    for (const std::string& l : lines) std::fputs(l.c_str(), stdout);
    std::printf("distance = exact point-to-segment distance to drivable centre-lines (%s); raster_d = max |bilinear "
                "raster - exact| at the fixes; p95 = nearest rank\n",
                ToString(params.projection.kind).c_str());
    JsonObject result;
    if (jobs.size() == 1) {
      result.Add("osm", jobs[0].osm).Add("gps", jobs[0].gps).Add("fixes", static_cast<long long>(last.n))
          .Add("mean_m", last.mean_m).Add("p95_m", last.p95_m).Add("max_m", last.max_m);
    } else {
      double sum = 0.0;
      for (double d : pooled) sum += d;
      result.Add("fixes", static_cast<long long>(pooled.size())).Add("mean_m", sum / pooled.size())
          .Add("p95_m", Percentile(pooled, 95)).Add("max_m", Percentile(pooled, 100));
    }
    result.AddRaw("sequences", JsonList(rows));
    if (all_ref) result.Add("max_abs_diff_vs_readme_m", worst_diff).AddBool("agrees_within_0_1_m", worst_diff <= 0.1);
    PrintResult(result);
    *exit_code = 0;
  });
}

void RegisterCompile(CLI::App* map_cmd, int* exit_code) {
  auto* cmd = map_cmd->add_subcommand(
      "compile", "Compile an OSM extract into the binary map cache (roads, distance raster, features)\n"
                 "Example: maploc map compile --osm data/kitti_06/kitti_06.osm --cache-dir build/map-cache");
  auto o = std::make_shared<MapOptions>();
  auto osm = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto cache_dir = std::make_shared<std::string>("build/map-cache");
  cmd->add_option("--osm", *osm, "OSM extract (.osm / .osm.pbf)")->required();
  cmd->add_option("--out", *out, "Write the compiled map to this file (default: the cache entry in --cache-dir)");
  cmd->add_option("--cache-dir", *cache_dir, "Cache folder (default build/map-cache)");
  AddMapOptions(cmd, o.get());
  cmd->callback([=] {
    const MapParams params = ParamsFrom(*o);
    Stopwatch sw;
    Map map = out->empty() ? Map::LoadOrCompile(*osm, params, *cache_dir) : Map::Compile(*osm, params);
    if (!out->empty()) map.Save(*out);
    const CompileStats& st = map.stats();
    std::printf("%s: %zu road nodes, %zu ways, %zu segments (%.1f km), %zu features; raster %d x %d at %.2f m\n",
                osm->c_str(), map.roads().nodes().size(), map.roads().ways().size(), map.roads().segments().size(),
                map.roads().TotalLengthM() / 1000.0, map.features().size(), map.distance().width(),
                map.distance().height(), map.distance().resolution_m());
    std::printf("%s in %.1f ms (load %.1f, network %.1f, raster %.1f) -> %s\n", st.from_cache ? "cache hit" : "compiled",
                sw.ElapsedMs(), st.load_ms, st.network_ms, st.raster_ms, out->empty() ? st.cache_path.c_str() : out->c_str());
    *exit_code = 0;
  });
}

void RegisterInfo(CLI::App* map_cmd, int* exit_code) {
  auto* cmd = map_cmd->add_subcommand(
      "info", "Summary of an OSM extract or a compiled map: projection, roads by class, features, raster\n"
              "Example: maploc map info --map data/kitti_06/kitti_06.osm");
  auto o = std::make_shared<MapOptions>();
  auto path = std::make_shared<std::string>();
  cmd->add_option("--map", *path, "OSM extract or compiled .maploc-map file")->required();
  auto features_csv = std::make_shared<std::string>();
  cmd->add_option("--features-csv", *features_csv,
                  "Also write the features as CSV id,x,y,cov_xx,cov_xy,cov_yy,cov_known (id = index; the graph "
                  "node's features_csv; cov_known 0: OSM positions are not surveyed)");
  AddMapOptions(cmd, o.get());
  cmd->callback([=] {
    const bool compiled = path->size() > 11 && path->substr(path->size() - 11) == ".maploc-map";
    const Map map = compiled ? Map::LoadCache(*path) : Map::Compile(*path, ParamsFrom(*o));
    std::printf("source      %s (key %016llx)\n", map.source_path().c_str(), static_cast<unsigned long long>(map.source_key()));
    std::printf("projection  %s\n", map.projection().Describe().c_str());
    const RoadNetwork& r = map.roads();
    std::printf("roads       %zu nodes, %zu ways, %zu segments, %.2f km, box [%.1f, %.1f] x [%.1f, %.1f] m\n",
                r.nodes().size(), r.ways().size(), r.segments().size(), r.TotalLengthM() / 1000.0, r.min_map().x(),
                r.max_map().x(), r.min_map().y(), r.max_map().y());
    std::map<std::string, std::pair<int, double>> by_class;
    int oneway = 0;
    for (const RoadWay& w : r.ways()) {
      auto& c = by_class[w.highway];
      ++c.first;
      for (int s = w.first_segment; s < w.first_segment + w.num_segments; ++s) c.second += r.segments()[s].length_m;
      oneway += w.oneway != Oneway::kNo;
    }
    for (const auto& [k, v] : by_class) std::printf("  %-16s %4d ways %8.2f km\n", k.c_str(), v.first, v.second / 1000.0);
    std::printf("  oneway ways %d\n", oneway);
    std::map<std::string, int> kinds;
    for (const MapFeature& f : map.features().features()) ++kinds[f.kind];
    std::printf("features    %zu\n", map.features().size());
    for (const auto& [k, v] : kinds) std::printf("  %-28s %d\n", k.c_str(), v);
    std::printf("raster      %d x %d cells at %.2f m, origin (%.1f, %.1f)\n", map.distance().width(),
                map.distance().height(), map.distance().resolution_m(), map.distance().origin_map().x(),
                map.distance().origin_map().y());
    std::printf("data        (c) OpenStreetMap contributors, ODbL 1.0\n");
    if (!features_csv->empty()) {
      std::FILE* f = std::fopen(features_csv->c_str(), "w");
      if (!f) throw Error(*features_csv + ": cannot open for writing");
      std::fprintf(f, "id,x,y,cov_xx,cov_xy,cov_yy,cov_known\n");
      int id = 0;
      for (const MapFeature& ft : map.features().features()) {
        std::fprintf(f, "%d,%.4f,%.4f,%.6g,%.6g,%.6g,0\n", id++, ft.p_map.x(), ft.p_map.y(), ft.cov_m2(0, 0),
                     ft.cov_m2(0, 1), ft.cov_m2(1, 1));
      }
      std::fclose(f);
      std::printf("wrote %zu features to %s\n", map.features().size(), features_csv->c_str());
    }
    *exit_code = 0;
  });
}

}  // namespace
}  // namespace maploc::map::cli_detail

namespace maploc {
void RegisterMapCli(cli::Cli& cli) {
  using namespace maploc::map::cli_detail;
  auto* map_cmd = cli.root->add_subcommand("map", "Digital map: OSM roads, distance raster, Path-Map, features\n"
                                                   "Example: maploc map gps-check --seq 00");
  map_cmd->require_subcommand(1);
  RegisterCompile(map_cmd, &cli.exit_code);
  RegisterInfo(map_cmd, &cli.exit_code);
  RegisterGpsCheck(map_cmd, &cli.exit_code);
  RegisterRender(map_cmd, &cli.exit_code);
  RegisterBench(cli.bench, &cli.exit_code);
}
}  // namespace maploc
