// `maploc bench map`: compile time of a 2 km x 2 km raster at 0.5 m, look-up cost, query costs.
#include <algorithm>
#include <filesystem>
#include <random>
#include <sched.h>

#include "cli_common.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/se2.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/time.hpp"

namespace maploc::map::cli_detail {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Query points with the access pattern of the MCL (algorithms.md §3.2): particles x trajectory
// points, i.e. short random walks (1 m steps) from random starts within the road box.
std::vector<Eigen::Vector2d> WalkPoints(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, size_t n,
                                        size_t walk_len, std::mt19937* rng) {
  std::uniform_real_distribution<double> ux(lo.x(), hi.x()), uy(lo.y(), hi.y()), ua(-M_PI, M_PI);
  std::normal_distribution<double> turn(0.0, 0.05);
  std::vector<Eigen::Vector2d> out;
  out.reserve(n);
  while (out.size() < n) {
    Eigen::Vector2d p(ux(*rng), uy(*rng));
    double a = ua(*rng);
    for (size_t k = 0; k < walk_len && out.size() < n; ++k) {
      out.push_back(p);
      a += turn(*rng);
      p += Eigen::Vector2d(std::cos(a), std::sin(a));
    }
  }
  return out;
}

template <typename Fn>
double NsPerCall(size_t n, int repeats, Fn fn, double* sink) {
  std::vector<double> t;
  for (int r = 0; r < repeats; ++r) {
    Stopwatch sw;
    double s = 0.0;
    for (size_t i = 0; i < n; ++i) s += fn(i);
    t.push_back(sw.ElapsedMs() * 1e6 / n);
    *sink += s;
  }
  return Median(t);
}

// Every figure of one `maploc bench map` run.
struct BenchFigures {
  int cpus = -1, rep = 3;
  std::vector<double> compile_ms, t_total, t_ras, t_edt, t_cor, t_edt_only, t_mcl;
  double ns_hot = 0, ns_mcl = 0, ns_grad = 0, ns_walk = 0, ns_uniform = 0, ns_load = 0;
  double ns_seg = 0, ns_seg_h = 0, ns_feat = 0;
  double err_mean = 0, err_max = 0;
  double sink = 0.0;
  int big_w = 0, big_h = 0;
};

// 1. Full compile of the extract (parse + project + raster).
Map MeasureCompile(const std::string& osm, const MapParams& params, int repeats, BenchFigures* f) {
  Map map;
  for (int r = 0; r < std::max(1, repeats / 2); ++r) {
    map = Map::Compile(osm, params);
    f->compile_ms.push_back(map.stats().total_ms);
  }
  return map;
}

// 2. The acceptance case: a 2 km x 2 km raster at 0.5 m (4000 x 4000 cells) of these roads.
DistanceMap MeasureRaster(const Map& map, const MapParams& params, const Eigen::Vector2d& centre,
                          const Eigen::Vector2d& half, int repeats, BenchFigures* f) {
  RasterParams rp = params.raster;
  rp.resolution_m = 0.5;
  DistanceMap big;
  for (int r = 0; r < repeats; ++r) {
    Stopwatch sw;
    big = DistanceMap::Build(map.roads(), rp, centre - half, centre + half);
    f->t_total.push_back(sw.ElapsedMs());
    f->t_ras.push_back(big.build_stats().rasterise_ms);
    f->t_edt.push_back(big.build_stats().edt_ms);
    f->t_cor.push_back(big.build_stats().correct_ms);
  }
  for (int r = 0; r < repeats; ++r) {
    RasterParams raw = rp;
    raw.subpixel_correction = false;
    f->t_edt_only.push_back(DistanceMap::Build(map.roads(), raw, centre - half, centre + half).build_stats().edt_ms);
  }
  f->big_w = big.width();
  f->big_h = big.height();
  return big;
}

// The MCL chamfer pattern (algorithms.md 3.2): 1000 particles around a pose, each mapping a
// 200-point, 1 m spaced trajectory along the roads into the map (transform + look-up) [ns/point].
void MeasureMclPattern(const Map& map, const DistanceMap& big, std::mt19937* rng, BenchFigures* f) {
  // a trajectory along the roads: the route between two far-apart road nodes, 1 m spacing
  const auto& nodes = map.roads().nodes();
  PathMap route = PathMap::FromRoute(map.roads(), nodes.front().p_map, nodes[nodes.size() / 2].p_map, PathMapParams{}, false);
  std::vector<Eigen::Vector2d> traj;
  for (size_t k = 0; k < std::min<size_t>(200, route.nodes().size()); ++k)
    traj.push_back(route.nodes()[k].p_map - route.nodes()[0].p_map);
  const size_t num_particles = 1000;
  std::vector<maploc::SE2> particles;
  std::normal_distribution<double> pos(0.0, 5.0), ang(0.0, 3.0 * M_PI / 180);
  for (size_t i = 0; i < num_particles; ++i)
    particles.emplace_back(route.nodes()[0].p_map.x() + pos(*rng), route.nodes()[0].p_map.y() + pos(*rng), ang(*rng));
  for (int r = 0; r < f->rep * 4; ++r) {
    Stopwatch sw;
    double s = 0.0;
    for (const maploc::SE2& T : particles) {
      const double c = std::cos(T.theta), si = std::sin(T.theta);
      float cost = 0.0f;
      for (const Eigen::Vector2d& p : traj)
        cost += std::min(big.Distance(T.x + c * p.x() - si * p.y(), T.y + si * p.x() + c * p.y()), 15.0f);
      s += cost;
    }
    f->t_mcl.push_back(sw.ElapsedMs() * 1e6 / (num_particles * traj.size()));
    f->sink += s;
  }
  f->ns_mcl = Median(f->t_mcl);
}

// 3. Look-ups on the 2 km grid.
//  hot:     4096 points on roads, repeated (cells and points cache-resident): the pure cost.
//  mcl:     MeasureMclPattern.
//  walks:   short random walks from random starts anywhere (new cache lines at every step).
//  uniform: independent random points over the 64 MB grid (DRAM-latency bound).
void MeasureLookups(const Map& map, const DistanceMap& big, const std::vector<Eigen::Vector2d>& walk,
                    const std::vector<Eigen::Vector2d>& uniform, std::mt19937* rng, BenchFigures* f) {
  const size_t n = walk.size(), n_hot = 4096;
  f->ns_hot = NsPerCall(n, f->rep, [&](size_t i) {
    const Eigen::Vector2d& p = walk[i & (n_hot - 1)];
    return big.Distance(p.x(), p.y());
  }, &f->sink);
  MeasureMclPattern(map, big, rng, f);
  f->ns_walk = NsPerCall(n, f->rep, [&](size_t i) { return big.Distance(walk[i].x(), walk[i].y()); }, &f->sink);
  f->ns_grad = NsPerCall(n, f->rep, [&](size_t i) {
    float gx, gy;
    const Eigen::Vector2d& p = walk[i & (n_hot - 1)];
    return big.Distance(p.x(), p.y(), &gx, &gy) + gx;
  }, &f->sink);
  f->ns_uniform = NsPerCall(n, f->rep, [&](size_t i) { return big.Distance(uniform[i].x(), uniform[i].y()); }, &f->sink);
  f->ns_load = NsPerCall(n, f->rep, [&](size_t i) {  // baseline: one float load per point
    const Eigen::Vector2d& p = walk[i & (n_hot - 1)];
    return big.distances_m()[big.CellIndex(p.x(), p.y())];
  }, &f->sink);
}

// 4. Exact queries (vector geometry); headings = the road's own +- 10 deg, as a vehicle drives.
void MeasureQueries(const Map& map, const std::vector<Eigen::Vector2d>& walk, std::mt19937* rng, BenchFigures* f) {
  const size_t nq = 200000;
  std::vector<double> headings(nq);
  std::normal_distribution<double> hn(0.0, 10.0 * M_PI / 180);
  for (size_t i = 0; i < nq; ++i) {
    const SegmentHit h = map.roads().NearestSegment(walk[i]);
    headings[i] = map.roads().segments()[h.segment].heading_rad + (i % 2 ? M_PI : 0.0) + hn(*rng);
  }
  f->ns_seg = NsPerCall(nq, f->rep, [&](size_t i) { return map.roads().NearestSegment(walk[i]).distance_m; }, &f->sink);
  f->ns_seg_h = NsPerCall(nq, f->rep, [&](size_t i) {
    return map.roads().NearestSegment(walk[i], headings[i], HeadingMetric{}).metric;
  }, &f->sink);
  f->ns_feat = NsPerCall(nq, f->rep, [&](size_t i) {
    return static_cast<double>(map.features().WithinRadius(walk[i], 30.0).size());
  }, &f->sink);
}

// Accuracy of the extract's own raster vs the exact distance, on the walk points inside it.
void MeasureAccuracy(const Map& map, const std::vector<Eigen::Vector2d>& walk, BenchFigures* f) {
  double max_err = 0.0, sum_err = 0.0;
  size_t n_err = 0;
  const DistanceMap& own = map.distance();
  const Eigen::Vector2d own_lo = own.origin_map(), own_hi = own.CellCentre(own.width() - 1, own.height() - 1);
  for (size_t i = 0; i < 400000 && n_err < 100000; ++i) {
    const Eigen::Vector2d& p = walk[i];
    if ((p.array() < own_lo.array()).any() || (p.array() > own_hi.array()).any()) continue;
    const double e = std::abs(own.Distance(p.x(), p.y()) - map.roads().NearestSegment(p).distance_m);
    max_err = std::max(max_err, e);
    sum_err += e;
    ++n_err;
  }
  f->err_mean = sum_err / std::max<size_t>(n_err, 1);
  f->err_max = max_err;
}

void PrintFigures(const std::string& osm, const BenchFigures& f) {
  std::printf("\n%-44s %12s\n", "measurement (median of repeats)", "value");
  auto spread = [](const std::vector<double>& v) {
    char b[64];
    std::snprintf(b, sizeof b, "(min %.1f, max %.1f)", *std::min_element(v.begin(), v.end()),
                  *std::max_element(v.begin(), v.end()));
    return std::string(b);
  };
  std::printf("%-44s %9.1f ms  %s\n", ("compile " + std::filesystem::path(osm).filename().string()).c_str(),
              Median(f.compile_ms), spread(f.compile_ms).c_str());
  std::printf("%-44s %9.1f ms  (%d x %d cells) %s\n", "raster 2 km x 2 km @ 0.5 m, total", Median(f.t_total), f.big_w,
              f.big_h, spread(f.t_total).c_str());
  std::printf("%-44s %9.1f ms\n", "  rasterise centre-lines", Median(f.t_ras));
  std::printf("%-44s %9.1f ms\n", "  exact EDT (F-H) + nearest seed", Median(f.t_edt));
  std::printf("%-44s %9.1f ms\n", "  sub-pixel correction + segment ids", Median(f.t_cor));
  std::printf("%-44s %9.1f ms\n", "  EDT with squared distances (no correction)", Median(f.t_edt_only));
  std::printf("%-44s %9.2f ns\n", "Distance() bilinear, hot (4096 points)", f.ns_hot);
  std::printf("%-44s %9.2f ns  %s\n", "MCL: transform + Distance(), 1000 x 200", f.ns_mcl, spread(f.t_mcl).c_str());
  std::printf("%-44s %9.2f ns\n", "Distance() + gradient, hot", f.ns_grad);
  std::printf("%-44s %9.2f ns\n", "Distance() random walks (cold cells)", f.ns_walk);
  std::printf("%-44s %9.2f ns\n", "Distance() uniform random (64 MB grid)", f.ns_uniform);
  std::printf("%-44s %9.2f ns\n", "baseline: nearest-cell float load, hot", f.ns_load);
  std::printf("%-44s %9.1f ns\n", "RoadNetwork::NearestSegment exact", f.ns_seg);
  std::printf("%-44s %9.1f ns\n", "RoadNetwork::NearestSegment heading-aware", f.ns_seg_h);
  std::printf("%-44s %9.1f ns\n", "features within 30 m (kd-tree)", f.ns_feat);
  std::printf("%-44s %9.3f / %.3f m\n", "extract raster vs exact |error| mean / max", f.err_mean, f.err_max);
  std::printf("(checksum %g; timings on a shared 2-core machine, see the spread of repeats)\n", f.sink > 0 ? 1.0 : 0.0);
  JsonObject res;
  res.Add("osm", osm).Add("cpus", f.cpus).Add("repeats", f.rep).Add("compile_extract_ms", Median(f.compile_ms))
      .Add("raster_2km_0p5m_ms", Median(f.t_total)).Add("raster_cells", static_cast<long long>(f.big_w) * f.big_h)
      .Add("rasterise_ms", Median(f.t_ras)).Add("edt_ms", Median(f.t_edt)).Add("correct_ms", Median(f.t_cor))
      .Add("edt_plain_ms", Median(f.t_edt_only)).Add("raster_2km_min_ms", *std::min_element(f.t_total.begin(), f.t_total.end()))
      .Add("raster_2km_max_ms", *std::max_element(f.t_total.begin(), f.t_total.end()))
      .Add("lookup_hot_ns", f.ns_hot).Add("mcl_point_ns", f.ns_mcl).Add("lookup_grad_hot_ns", f.ns_grad)
      .Add("lookup_walk_cold_ns", f.ns_walk).Add("lookup_uniform_ns", f.ns_uniform)
      .Add("baseline_load_hot_ns", f.ns_load).Add("lookup_vs_load_ratio", f.ns_hot / f.ns_load)
      .Add("nearest_segment_ns", f.ns_seg).Add("nearest_segment_heading_ns", f.ns_seg_h).Add("features_30m_ns", f.ns_feat)
      .Add("raster_err_mean_m", f.err_mean).Add("raster_err_max_m", f.err_max)
      .AddBool("compile_le_1s", Median(f.t_total) <= 1000.0).AddBool("lookup_le_20ns", f.ns_hot <= 20.0 && f.ns_mcl <= 20.0);
  PrintResult(res);
}

void RunMapBench(const std::string& osm, const MapOptions& o, int repeats) {
  if (std::fopen(osm.c_str(), "rb") == nullptr)
    throw Error(osm + ": OSM extract not found (the benchmark reads the real data; set --osm)");
  const MapParams params = ParamsFrom(o);
  BenchFigures f;
  cpu_set_t set;
  CPU_ZERO(&set);
  f.cpus = sched_getaffinity(0, sizeof set, &set) == 0 ? CPU_COUNT(&set) : -1;
  std::printf("CPUs in affinity mask: %d%s\n", f.cpus, f.cpus == 1 ? " (pinned)" : " (not pinned: use taskset -c 1)");
  const Map map = MeasureCompile(osm, params, repeats, &f);
  const Eigen::Vector2d centre = 0.5 * (map.roads().min_map() + map.roads().max_map());
  const Eigen::Vector2d half(1000.0 - 0.25, 1000.0 - 0.25);  // (4000 - 1) cells of 0.5 m span 1999.5 m
  const DistanceMap big = MeasureRaster(map, params, centre, half, repeats, &f);
  std::mt19937 rng(7);
  const size_t n = 1 << 21;
  const auto walk = WalkPoints(centre - half * 0.9, centre + half * 0.9, n, 200, &rng);
  const auto uniform = WalkPoints(centre - half * 0.9, centre + half * 0.9, n, 1, &rng);
  f.rep = std::max(3, repeats);
  MeasureLookups(map, big, walk, uniform, &rng, &f);
  MeasureQueries(map, walk, &rng, &f);
  MeasureAccuracy(map, walk, &f);
  PrintFigures(osm, f);
}

}  // namespace

void RegisterBench(CLI::App* bench_cmd, int* exit_code) {
  auto* cmd = bench_cmd->add_subcommand(
      "map", "Map benchmarks: 2 km x 2 km raster compile at 0.5 m, distance look-up ns, query costs\n"
             "Example: taskset -c 1 maploc bench map --osm ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_00.osm");
  auto o = std::make_shared<MapOptions>();
  auto osm = std::make_shared<std::string>(DefaultDataPath("kitti_gps_osm_karlsruhe/osm/kitti_00.osm"));
  auto repeats = std::make_shared<int>(5);
  cmd->add_option("--osm", *osm, "OSM extract (default <project>/../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_00.osm)");
  cmd->add_option("--repeats", *repeats, "Repeats per measurement (median reported)");
  AddMapOptions(cmd, o.get());
  cmd->callback([=] {
    RunMapBench(*osm, *o, *repeats);
    *exit_code = 0;
  });
}

}  // namespace maploc::map::cli_detail
