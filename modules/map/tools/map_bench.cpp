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
    // 3. Look-ups on the 2 km grid.
    //  hot:     4096 points on roads, repeated (cells and points cache-resident): the pure cost.
    //  mcl:     the MCL chamfer pattern (algorithms.md 3.2): 1000 particles around a pose, each
    //           mapping a 200-point, 1 m spaced trajectory into the map (transform + look-up).
    //  walks:   short random walks from random starts anywhere (new cache lines at every step).
    //  uniform: independent random points over the 64 MB grid (DRAM-latency bound).
    std::mt19937 rng(7);
    const size_t n = 1 << 21;
    const auto walk = WalkPoints(centre - half * 0.9, centre + half * 0.9, n, 200, &rng);
    const auto uniform = WalkPoints(centre - half * 0.9, centre + half * 0.9, n, 1, &rng);
    double sink = 0.0;
    const int rep = std::max(3, *repeats);
    const size_t n_hot = 4096;
    const double ns_hot = NsPerCall(n, rep, [&](size_t i) {
      const Eigen::Vector2d& p = walk[i & (n_hot - 1)];
      return big.Distance(p.x(), p.y());
    }, &sink);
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
      particles.emplace_back(route.nodes()[0].p_map.x() + pos(rng), route.nodes()[0].p_map.y() + pos(rng), ang(rng));
    std::vector<double> t_mcl;
    for (int r = 0; r < rep * 4; ++r) {
      Stopwatch sw;
      double s = 0.0;
      for (const maploc::SE2& T : particles) {
        const double c = std::cos(T.theta), si = std::sin(T.theta);
        float cost = 0.0f;
        for (const Eigen::Vector2d& p : traj)
          cost += std::min(big.Distance(T.x + c * p.x() - si * p.y(), T.y + si * p.x() + c * p.y()), 15.0f);
        s += cost;
      }
      t_mcl.push_back(sw.ElapsedMs() * 1e6 / (num_particles * traj.size()));
      sink += s;
    }
    const double ns_mcl = Median(t_mcl);
    const double ns_walk = NsPerCall(n, rep, [&](size_t i) { return big.Distance(walk[i].x(), walk[i].y()); }, &sink);
    const double ns_grad = NsPerCall(n, rep, [&](size_t i) {
      float gx, gy;
      const Eigen::Vector2d& p = walk[i & (n_hot - 1)];
      return big.Distance(p.x(), p.y(), &gx, &gy) + gx;
    }, &sink);
    const double ns_uniform = NsPerCall(n, rep, [&](size_t i) { return big.Distance(uniform[i].x(), uniform[i].y()); }, &sink);
    const double ns_load = NsPerCall(n, rep, [&](size_t i) {  // baseline: one float load per point
      const Eigen::Vector2d& p = walk[i & (n_hot - 1)];
      return big.distances_m()[big.CellIndex(p.x(), p.y())];
    }, &sink);
    // 4. Exact queries (vector geometry); headings = the road's own +- 10 deg, as a vehicle drives.
    const size_t nq = 200000;
    std::vector<double> headings(nq);
    std::normal_distribution<double> hn(0.0, 10.0 * M_PI / 180);
    for (size_t i = 0; i < nq; ++i) {
      const SegmentHit h = map.roads().NearestSegment(walk[i]);
      headings[i] = map.roads().segments()[h.segment].heading_rad + (i % 2 ? M_PI : 0.0) + hn(rng);
    }
    const double ns_seg = NsPerCall(nq, rep, [&](size_t i) { return map.roads().NearestSegment(walk[i]).distance_m; }, &sink);
    const double ns_seg_h = NsPerCall(nq, rep, [&](size_t i) {
      return map.roads().NearestSegment(walk[i], headings[i], HeadingMetric{}).metric;
    }, &sink);
    const double ns_feat = NsPerCall(nq, rep, [&](size_t i) {
      return static_cast<double>(map.features().WithinRadius(walk[i], 30.0).size());
    }, &sink);
    // accuracy of the extract's own raster vs the exact distance, on the walk points inside it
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
    sum_err /= std::max<size_t>(n_err, 1);
    std::printf("\n%-44s %12s\n", "measurement (median of repeats)", "value");
    auto spread = [](const std::vector<double>& v) {
      char b[64];
      std::snprintf(b, sizeof b, "(min %.1f, max %.1f)", *std::min_element(v.begin(), v.end()),
                    *std::max_element(v.begin(), v.end()));
      return std::string(b);
    };
    std::printf("%-44s %9.1f ms  %s\n", ("compile " + std::filesystem::path(*osm).filename().string()).c_str(),
                Median(compile_ms), spread(compile_ms).c_str());
    std::printf("%-44s %9.1f ms  (%d x %d cells) %s\n", "raster 2 km x 2 km @ 0.5 m, total", Median(t_total), big.width(),
                big.height(), spread(t_total).c_str());
    std::printf("%-44s %9.1f ms\n", "  rasterise centre-lines", Median(t_ras));
    std::printf("%-44s %9.1f ms\n", "  exact EDT (F-H) + nearest seed", Median(t_edt));
    std::printf("%-44s %9.1f ms\n", "  sub-pixel correction + segment ids", Median(t_cor));
    std::printf("%-44s %9.1f ms\n", "  EDT with squared distances (no correction)", Median(t_edt_only));
    std::printf("%-44s %9.2f ns\n", "Distance() bilinear, hot (4096 points)", ns_hot);
    std::printf("%-44s %9.2f ns  %s\n", "MCL: transform + Distance(), 1000 x 200", ns_mcl, spread(t_mcl).c_str());
    std::printf("%-44s %9.2f ns\n", "Distance() + gradient, hot", ns_grad);
    std::printf("%-44s %9.2f ns\n", "Distance() random walks (cold cells)", ns_walk);
    std::printf("%-44s %9.2f ns\n", "Distance() uniform random (64 MB grid)", ns_uniform);
    std::printf("%-44s %9.2f ns\n", "baseline: nearest-cell float load, hot", ns_load);
    std::printf("%-44s %9.1f ns\n", "RoadNetwork::NearestSegment exact", ns_seg);
    std::printf("%-44s %9.1f ns\n", "RoadNetwork::NearestSegment heading-aware", ns_seg_h);
    std::printf("%-44s %9.1f ns\n", "features within 30 m (kd-tree)", ns_feat);
    std::printf("%-44s %9.3f / %.3f m\n", "extract raster vs exact |error| mean / max", sum_err, max_err);
    std::printf("(checksum %g; timings on a shared 2-core machine, see the spread of repeats)\n", sink > 0 ? 1.0 : 0.0);
    JsonObject res;
    res.Add("osm", *osm).Add("cpus", cpus).Add("repeats", rep).Add("compile_extract_ms", Median(compile_ms))
        .Add("raster_2km_0p5m_ms", Median(t_total)).Add("raster_cells", static_cast<long long>(big.width()) * big.height())
        .Add("rasterise_ms", Median(t_ras)).Add("edt_ms", Median(t_edt)).Add("correct_ms", Median(t_cor))
        .Add("edt_plain_ms", Median(t_edt_only)).Add("raster_2km_min_ms", *std::min_element(t_total.begin(), t_total.end()))
        .Add("raster_2km_max_ms", *std::max_element(t_total.begin(), t_total.end()))
        .Add("lookup_hot_ns", ns_hot).Add("mcl_point_ns", ns_mcl).Add("lookup_grad_hot_ns", ns_grad)
        .Add("lookup_walk_cold_ns", ns_walk).Add("lookup_uniform_ns", ns_uniform)
        .Add("baseline_load_hot_ns", ns_load).Add("lookup_vs_load_ratio", ns_hot / ns_load)
        .Add("nearest_segment_ns", ns_seg).Add("nearest_segment_heading_ns", ns_seg_h).Add("features_30m_ns", ns_feat)
        .Add("raster_err_mean_m", sum_err).Add("raster_err_max_m", max_err)
        .AddBool("compile_le_1s", Median(t_total) <= 1000.0).AddBool("lookup_le_20ns", ns_hot <= 20.0 && ns_mcl <= 20.0);
    PrintResult(res);
    *exit_code = 0;
  });
}

}  // namespace maploc::map::cli_detail
