// `maploc bench pathmap`: update time of the Path-Map MCL (paper B) at 1000 / 2000 particles and
// its error, on a synthetic curved path (known answer) or on a real KITTI drive (OSM road route
// as Path-Map, OSM point features as map features, simulated landmark observations of them).
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <random>
#include <sstream>

#include "maploc/common/error.hpp"
#include "maploc/common/kitti.hpp"
#include "maploc/common/data_dir.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/stopwatch.hpp"
#include "maploc/common/time.hpp"
#include "maploc/map/map.hpp"
#include "maploc/mcl/pathmap/path_map_adapter.hpp"
#include "pathmap_cli.hpp"
#include "maploc/mcl/pathmap/pathmap_mcl.hpp"
#include "maploc/mcl/pathmap/synthetic.hpp"
#include "maploc/common/build_paths.hpp"

namespace maploc::pathmap {
namespace {

struct BenchOptions {
  std::string particles = "1000,2000";
  int repeats = 3;
  double length_m = 1000.0;
  std::string data_dir = DefaultDataDir(MAPLOC_SOURCE_DIR);
  std::string seq;  // empty: synthetic
  int max_frames = 0;
  double lm_range_m = 30.0, lm_sigma_m = 0.3, lm_miss = 0.2;
  double odom_pct = 2.5, odom_deg_per_m = 0.01;
  uint64_t seed = 1;
};

std::vector<int> ParseList(const std::string& s) {
  std::vector<int> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      v.push_back(std::stoi(item));
    } catch (const std::exception&) {
      throw Error("--particles: '" + item + "' is not an integer (expected e.g. 1000,2000)");
    }
    if (v.back() < 1) throw Error("--particles: " + item + " must be >= 1");
  }
  if (v.empty()) throw Error("--particles: empty list");
  return v;
}

// A real drive as a SyntheticWorld: truth = projected RTK fixes with the heading of travel,
// odometry = true increments + white noise (pct of the step, deg per metre), landmarks = the
// extract's point features within range (noise, misses). Not the scenario generator
// (`maploc scenario` of the mcl module); only to time and sanity-check the filter on real maps.
SyntheticWorld RealWorld(const BenchOptions& o, PathMapData* pm, double* route_km) {
  const std::string base = o.data_dir + "/kitti_gps_osm_karlsruhe";
  const std::string osm = base + "/osm/kitti_" + o.seq + ".osm", gps = base + "/gps_per_odometry_frame/" + o.seq + ".csv";
  for (const std::string& f : {osm, gps})
    if (!std::filesystem::exists(f)) throw Error(f + ": not found (set --data to a folder laid out like ../shared/data)");
  const map::Map m = map::Map::Compile(osm, map::MapParams{});
  std::vector<Eigen::Vector2d> track;
  for (const auto& row : kitti::ReadGpsCsv(gps)) track.push_back(m.projection().Forward({row.lat_deg, row.lon_deg}));
  if (o.max_frames > 0 && track.size() > static_cast<size_t>(o.max_frames)) track.resize(o.max_frames);
  const map::PathMap path = RoutePathMap(m, track, RouteParams{});
  *pm = FromMapPathMap(path);
  *route_km = path.LengthM() / 1000.0;

  SyntheticWorld w;
  w.map = *pm;
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  double heading = 0.0;
  for (size_t i = 0; i < track.size(); ++i) {
    size_t a = i, b = i;
    while (a > 0 && (track[i] - track[a]).norm() < 1.5) --a;
    while (b + 1 < track.size() && (track[b] - track[i]).norm() < 1.5) ++b;
    const Eigen::Vector2d d = track[b] - track[a];
    if (d.norm() > 1.0) heading = std::atan2(d.y(), d.x());
    w.truth.push_back(SE2(track[i].x(), track[i].y(), heading));
  }
  const double lv = o.lm_sigma_m * o.lm_sigma_m;
  for (size_t k = 0; k + 1 < w.truth.size(); ++k) {
    const SE2 d = Between(w.truth[k], w.truth[k + 1]);
    const double dist = std::hypot(d.x, d.y);
    const double st = 0.01 * o.odom_pct * dist, sh = o.odom_deg_per_m * M_PI / 180.0 * dist + 1e-4;
    OdometryStep u;
    u.delta = SE2(d.x + st * n01(rng), d.y + st * n01(rng), d.theta + sh * n01(rng));
    u.cov = Eigen::Vector3d(st * st + 1e-6, st * st + 1e-6, sh * sh).asDiagonal();
    w.odometry.push_back(u);
    std::vector<LandmarkObs> obs;
    const SE2 inv = w.truth[k + 1].Inverse();
    for (const MapFeature& f : pm->features) {
      const Eigen::Vector2d bpos = inv * f.p_map;
      if (bpos.norm() > o.lm_range_m || u01(rng) < o.lm_miss) continue;
      LandmarkObs z;
      z.x_body_m = bpos.x() + o.lm_sigma_m * n01(rng);
      z.y_body_m = bpos.y() + o.lm_sigma_m * n01(rng);
      z.cov_body = Eigen::Matrix2d::Identity() * lv;
      z.class_id = f.class_id;
      obs.push_back(z);
    }
    w.landmarks.push_back(std::move(obs));
  }
  return w;
}

struct RunResult {
  std::vector<double> update_ms, update_cpu_ms, err_m, err_in_range_m;
  int64_t updates = 0;
};

RunResult RunOnce(const SyntheticWorld& w, std::shared_ptr<const PathMapIndex> index, int n, uint64_t seed,
                  double lm_range_m) {
  PathMapMclParams p;
  p.num_particles = n;
  p.seed = seed;
  PathMapMcl f(p, index);
  GnssPrior g;  // a GNSS fix 3 m off with a stated 5 m std
  g.x = w.truth[0].x + 3.0;
  g.y = w.truth[0].y - 2.0;
  g.cov = Eigen::Matrix2d::Identity() * 25.0;
  if (!f.InitFromGnss(g)) throw Error("bench pathmap: GNSS init rejected");
  RunResult r;
  const double r2 = lm_range_m * lm_range_m;
  for (size_t k = 0; k < w.odometry.size(); ++k) {
    const int64_t before = f.counters().updates;
    const ThreadCpuStopwatch cpu_sw;  // the work done, not the scheduler (both are reported)
    Stopwatch sw;
    const PathMapEstimate& e = f.Step(w.odometry[k], w.landmarks[k].data(), w.landmarks[k].size());
    const double ms = sw.ElapsedMs(), cpu = cpu_sw.ElapsedMs();
    if (f.counters().updates > before) {
      r.update_ms.push_back(ms);
      r.update_cpu_ms.push_back(cpu);
    }
    const SE2& t = w.truth[k + 1];
    const double err = std::hypot(e.T_map_body.x - t.x, e.T_map_body.y - t.y);
    r.err_m.push_back(err);
    bool in_range = false;
    for (const MapFeature& mf : w.map.features)
      if ((mf.p_map.x() - t.x) * (mf.p_map.x() - t.x) + (mf.p_map.y() - t.y) * (mf.p_map.y() - t.y) < r2) {
        in_range = true;
        break;
      }
    if (in_range) r.err_in_range_m.push_back(err);
  }
  r.updates = f.counters().updates;
  return r;
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? std::nan("") : s / static_cast<double>(v.size());
}

void Bench(const BenchOptions& o) {
  cpu_set_t set;
  CPU_ZERO(&set);
  const int cpus = sched_getaffinity(0, sizeof set, &set) == 0 ? CPU_COUNT(&set) : -1;
  std::printf("CPUs in affinity mask: %d%s\n", cpus, cpus == 1 ? " (pinned)" : " (not pinned: use taskset -c 1)");
  SyntheticWorld w;
  double route_km = 0.0;
  std::string what;
  if (o.seq.empty()) {
    SyntheticParams sp;
    sp.curved = true;
    sp.length_m = o.length_m;
    sp.lateral_offset_m = 1.0;
    sp.landmark_sigma_m = o.lm_sigma_m;
    sp.landmark_range_m = o.lm_range_m;
    sp.seed = o.seed;
    w = MakeSyntheticWorld(sp);
    route_km = o.length_m / 1000.0;
    what = "synthetic curved path";
  } else {
    PathMapData pm;
    w = RealWorld(o, &pm, &route_km);
    what = "KITTI " + o.seq + " (OSM road route, OSM point features)";
  }
  auto index = std::make_shared<const PathMapIndex>(w.map, PathIndexParams{});
  std::printf("%s: route %.2f km, %zu nodes, %zu segments, %zu features, %zu steps\n", what.c_str(), route_km,
              w.map.nodes.size(), index->num_segments(), w.map.features.size(), w.odometry.size());
  std::printf("%-10s %8s %10s %10s %10s %10s %10s %10s %12s\n", "particles", "updates", "p50_ms", "p90_ms", "max_ms",
              "cpu_p50_ms", "mean_m", "max_m", "mean_inrng_m");
  JsonObject result;
  result.Add("input", what).Add("route_km", route_km).Add("steps", static_cast<long long>(w.odometry.size()));
  std::vector<std::string> rows;
  for (int n : ParseList(o.particles)) {
    std::vector<double> p50s, p90s, maxs, cpu50s;
    RunResult last;
    for (int r = 0; r < std::max(1, o.repeats); ++r) {
      last = RunOnce(w, index, n, o.seed, o.lm_range_m);  // same seed: same errors, timing repeats
      p50s.push_back(Percentile(last.update_ms, 50));
      p90s.push_back(Percentile(last.update_ms, 90));
      maxs.push_back(Percentile(last.update_ms, 100));
      cpu50s.push_back(Percentile(last.update_cpu_ms, 50));
    }
    const double p50 = Percentile(p50s, 50), p90 = Percentile(p90s, 50), mx = Percentile(maxs, 50);
    const double cpu50 = Percentile(cpu50s, 50);
    const double spread = (Percentile(p50s, 100) - Percentile(p50s, 0)) / std::max(p50, 1e-9);
    const double mean_e = Mean(last.err_m), max_e = Percentile(last.err_m, 100), mean_r = Mean(last.err_in_range_m);
    std::printf("%-10d %8lld %10.3f %10.3f %10.3f %10.3f %10.2f %10.2f %12.2f   (p50 spread over repeats %.0f%%)\n", n,
                static_cast<long long>(last.updates), p50, p90, mx, cpu50, mean_e, max_e, mean_r, 100 * spread);
    JsonObject row;
    row.Add("particles", n).Add("update_p50_ms", p50).Add("update_p90_ms", p90).Add("update_max_ms", mx).Add("update_cpu_p50_ms", cpu50)
        .Add("p50_spread", spread).Add("mean_m", mean_e).Add("median_m", Percentile(last.err_m, 50))
        .Add("max_m", max_e).Add("mean_in_range_m", mean_r)
        .Add("in_range_fraction", static_cast<double>(last.err_in_range_m.size()) / std::max<size_t>(1, last.err_m.size()));
    rows.push_back(row.Str());
  }
  result.Add("cpus", cpus).Add("repeats", o.repeats).AddRaw("runs", JsonList(rows));
  PrintResult(result);
}

}  // namespace

void RegisterPathMapCli(cli::Cli& cli) {
  auto o = std::make_shared<BenchOptions>();
  CLI::App* cmd = cli.bench->add_subcommand(
      "pathmap",
      "Path-Map MCL (paper B): update time at 1000/2000 particles and position error\n"
      "Examples: taskset -c 1 maploc bench pathmap\n"
      "          taskset -c 1 maploc bench pathmap --seq 00 --data ../shared/data");
  cmd->add_option("--particles", o->particles, "Comma-separated particle counts (default 1000,2000)");
  cmd->add_option("--repeats", o->repeats, "Timing repeats per count; medians reported (default 3)");
  cmd->add_option("--length", o->length_m, "Synthetic path length [m] (default 1000)");
  cmd->add_option("--seq", o->seq, "KITTI sequence (00, 05, 07, 09, ...) for the real-map mode; empty = synthetic");
  cmd->add_option("--data", o->data_dir, "Data folder laid out like ../shared/data (default <project>/../shared/data)");
  cmd->add_option("--max-frames", o->max_frames, "Real mode: use only the first N frames (0 = all)");
  cmd->add_option("--lm-range", o->lm_range_m, "Landmark detection range [m] (default 30)");
  cmd->add_option("--lm-sigma", o->lm_sigma_m, "Landmark position noise [m] (default 0.3)");
  cmd->add_option("--lm-miss", o->lm_miss, "Real mode: landmark miss probability (default 0.2)");
  cmd->add_option("--odom-pct", o->odom_pct, "Real mode: odometry translation noise [% of the step] (default 2.5)");
  cmd->add_option("--odom-deg-per-m", o->odom_deg_per_m, "Real mode: odometry heading noise [deg/m] (default 0.01)");
  cmd->add_option("--seed", o->seed, "Random seed (default 1)");
  cmd->callback([o, &cli] {
    Bench(*o);
    cli.exit_code = 0;
  });
}

}  // namespace maploc::pathmap
