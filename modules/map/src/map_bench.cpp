// `maploc bench map`: compile time of a 2 km x 2 km raster at 0.5 m, look-up cost, query costs.
#include <algorithm>
#include <random>
#include <sched.h>

#include "cli_common.hpp"
#include "maploc/common/error.hpp"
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
    if (std::fopen(osm->c_str(), "rb") == nullptr)
      throw Error(*osm + ": OSM extract not found (the benchmark reads the real data; set --osm)");
    const MapParams params = ParamsFrom(*o);
    cpu_set_t set;
    CPU_ZERO(&set);
    const int cpus = sched_getaffinity(0, sizeof set, &set) == 0 ? CPU_COUNT(&set) : -1;
    std::printf("CPUs in affinity mask: %d%s\n", cpus, cpus == 1 ? " (pinned)" : " (not pinned: use taskset -c 1)");

    // 1. Full compile of the extract (parse + project + raster) and the cache round trip.
    std::vector<double> compile_ms;
    Map map;
    for (int r = 0; r < std::max(1, *repeats / 2); ++r) {
      map = Map::Compile(*osm, params);
      compile_ms.push_back(map.stats().total_ms);
    }
    const Eigen::Vector2d centre = 0.5 * (map.roads().min_map() + map.roads().max_map());
    // 2. The acceptance case: a 2 km x 2 km raster at 0.5 m (4000 x 4000 cells) of these roads.
    RasterParams rp = params.raster;
    rp.resolution_m = 0.5;
    const Eigen::Vector2d half(1000.0 - 0.25, 1000.0 - 0.25);  // (4000 - 1) cells of 0.5 m span 1999.5 m
    std::vector<double> t_total, t_ras, t_edt, t_cor;
    DistanceMap big;
    for (int r = 0; r < *repeats; ++r) {
      Stopwatch sw;
      big = DistanceMap::Build(map.roads(), rp, centre - half, centre + half);
      t_total.push_back(sw.ElapsedMs());
      t_ras.push_back(big.build_stats().rasterise_ms);
      t_edt.push_back(big.build_stats().edt_ms);
      t_cor.push_back(big.build_stats().correct_ms);
    }
    std::vector<double> t_edt_only;
    for (int r = 0; r < *repeats; ++r) {
      RasterParams raw = rp;
      raw.subpixel_correction = false;
      t_edt_only.push_back(DistanceMap::Build(map.roads(), raw, centre - half, centre + half).build_stats().edt_ms);
    }
    // 3. Look-ups on the 2 km grid: MCL-like walks, and uniform random (cache-miss bound).
    std::mt19937 rng(7);
    const size_t n = 1 << 21;
    const auto walk = WalkPoints(centre - half * 0.9, centre + half * 0.9, n, 200, &rng);
    const auto uniform = WalkPoints(centre - half * 0.9, centre + half * 0.9, n, 1, &rng);
    double sink = 0.0;
    const int rep = std::max(3, *repeats);
    const double ns_walk = NsPerCall(n, rep, [&](size_t i) { return big.Distance(walk[i].x(), walk[i].y()); }, &sink);
    const double ns_grad = NsPerCall(n, rep, [&](size_t i) {
      float gx, gy;
      return big.Distance(walk[i].x(), walk[i].y(), &gx, &gy) + gx;
    }, &sink);
    const double ns_uniform = NsPerCall(n, rep, [&](size_t i) { return big.Distance(uniform[i].x(), uniform[i].y()); }, &sink);
    const double ns_load = NsPerCall(n, rep, [&](size_t i) {  // baseline: one float load per point
      return big.distances_m()[big.CellIndex(walk[i].x(), walk[i].y())];
    }, &sink);
    // 4. Exact queries (vector geometry).
    const size_t nq = 200000;
    const double ns_seg = NsPerCall(nq, rep, [&](size_t i) { return map.roads().NearestSegment(walk[i]).distance_m; }, &sink);
    const double ns_seg_h = NsPerCall(nq, rep, [&](size_t i) {
      return map.roads().NearestSegment(walk[i], 0.3 * i, HeadingMetric{}).metric;
    }, &sink);
    const double ns_feat = NsPerCall(nq, rep, [&](size_t i) {
      return static_cast<double>(map.features().WithinRadius(walk[i], 30.0).size());
    }, &sink);
    // accuracy of the raster vs the exact distance on the walk points
    double max_err = 0.0, sum_err = 0.0;
    for (size_t i = 0; i < 100000; ++i) {
      const double e = std::abs(big.Distance(walk[i].x(), walk[i].y()) - map.roads().NearestSegment(walk[i]).distance_m);
      max_err = std::max(max_err, e);
      sum_err += e;
    }
    std::printf("\n%-44s %12s\n", "measurement (median of repeats)", "value");
    std::printf("%-44s %9.1f ms\n", ("compile " + *osm).substr(0, 44).c_str(), Median(compile_ms));
    std::printf("%-44s %9.1f ms  (%d x %d cells)\n", "raster 2 km x 2 km @ 0.5 m, total", Median(t_total), big.width(), big.height());
    std::printf("%-44s %9.1f ms\n", "  rasterise centre-lines", Median(t_ras));
    std::printf("%-44s %9.1f ms\n", "  exact EDT (F-H) + nearest seed", Median(t_edt));
    std::printf("%-44s %9.1f ms\n", "  sub-pixel correction + segment ids", Median(t_cor));
    std::printf("%-44s %9.1f ms\n", "  EDT with squared distances (no correction)", Median(t_edt_only));
    std::printf("%-44s %9.2f ns\n", "Distance() bilinear, MCL-like walks", ns_walk);
    std::printf("%-44s %9.2f ns\n", "Distance() + gradient, walks", ns_grad);
    std::printf("%-44s %9.2f ns\n", "Distance() uniform random (64 MB grid)", ns_uniform);
    std::printf("%-44s %9.2f ns\n", "baseline: one nearest-cell float load", ns_load);
    std::printf("%-44s %9.1f ns\n", "RoadNetwork::NearestSegment exact", ns_seg);
    std::printf("%-44s %9.1f ns\n", "RoadNetwork::NearestSegment heading-aware", ns_seg_h);
    std::printf("%-44s %9.1f ns\n", "features within 30 m (kd-tree)", ns_feat);
    std::printf("%-44s %9.3f / %.3f m\n", "raster vs exact |error| mean / max", sum_err / 100000, max_err);
    std::printf("(checksum %g; timings on a shared 2-core machine, see the spread of repeats)\n", sink > 0 ? 1.0 : 0.0);
    JsonObject res;
    res.Add("osm", *osm).Add("cpus", cpus).Add("repeats", rep).Add("compile_extract_ms", Median(compile_ms))
        .Add("raster_2km_0p5m_ms", Median(t_total)).Add("raster_cells", static_cast<long long>(big.width()) * big.height())
        .Add("rasterise_ms", Median(t_ras)).Add("edt_ms", Median(t_edt)).Add("correct_ms", Median(t_cor))
        .Add("edt_plain_ms", Median(t_edt_only))
        .Add("lookup_walk_ns", ns_walk).Add("lookup_grad_ns", ns_grad).Add("lookup_uniform_ns", ns_uniform)
        .Add("baseline_load_ns", ns_load).Add("lookup_vs_load_ratio", ns_walk / ns_load)
        .Add("nearest_segment_ns", ns_seg).Add("nearest_segment_heading_ns", ns_seg_h).Add("features_30m_ns", ns_feat)
        .Add("raster_err_mean_m", sum_err / 100000).Add("raster_err_max_m", max_err)
        .AddBool("compile_le_1s", Median(t_total) <= 1000.0).AddBool("lookup_le_20ns", ns_walk <= 20.0);
    PrintResult(res);
    *exit_code = 0;
  });
}

}  // namespace maploc::map::cli_detail
