// `maploc bench mcl` (one filter update, 2000 particles x 200 trajectory points, vs a naive
// implementation in the same run) and `maploc bench mcl-init` (paper A Fig. 4: initialisation
// time against map size, PR-aided vs exhaustive, on crops of the real extract).
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include <fmt/format.h>

#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/time.hpp"
#include "maploc/map/map.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "chamfer_kernels.hpp"
#include "mcl_tools.hpp"
#include "maploc/sim/scenario.hpp"

namespace maploc::mcl {

namespace {

/// Body-frame window of the drive: points every 1 m over the `length_m` before frame `end`.
std::vector<Eigen::Vector2f> WindowBefore(const Drive& d, size_t end, double length_m, int max_points,
                                          size_t* start_frame) {
  std::vector<Eigen::Vector2f> q;
  const SE2 inv = d.T_map_body[end].Inverse();
  double last = 1e18;
  size_t i = end;
  for (;; --i) {
    if (d.distance_m[end] - d.distance_m[i] > length_m || static_cast<int>(q.size()) >= max_points) break;
    if (last - d.distance_m[i] >= 1.0) {
      const Eigen::Vector2d p = inv * d.T_map_body[i].translation();
      q.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
      last = d.distance_m[i];
    }
    if (i == 0) break;
  }
  std::reverse(q.begin(), q.end());
  if (start_frame) *start_frame = i;
  return q;
}

size_t FrameAtDistance(const Drive& d, double dist_m) {
  size_t i = 0;
  while (i + 1 < d.distance_m.size() && d.distance_m[i] < dist_m) ++i;
  return i;
}

// The naive reference: array of structs in double, per-point SE(2) transform and the map's own
// general-purpose look-up (with its out-of-grid extrapolation), then the same weights.
struct NaiveParticle { double x, y, h, s, w; };
void NaiveUpdate(const map::DistanceMap& dt, std::vector<NaiveParticle>* ps,
                 const std::vector<Eigen::Vector2d>& q, double tau, double sigma) {
  double sum = 0;
  for (auto& p : *ps) {
    const SE2 T(p.x, p.y, p.h);
    double c = 0;
    for (const auto& qk : q) {
      const Eigen::Vector2d m = T * (p.s * qk);
      c += std::min<double>(dt.Distance(m.x(), m.y()), tau);
    }
    c /= q.size();
    p.w = std::exp(-c * c / (2 * sigma * sigma));
    sum += p.w;
  }
  for (auto& p : *ps) p.w /= sum;
}

struct BenchOptions {
  std::string data, seq = "00";
  int particles = 2000, points = 200, repeats = 50;
};

void RunBenchMcl(const BenchOptions& o, int* exit_code) {
  const DrivePaths paths = DrivePathsFor(o.data, o.seq);
  auto m = LoadMapCached(paths.osm);
  const Drive drive = LoadDrive(o.data, o.seq, *m);
  const size_t end = FrameAtDistance(drive, 2.0 * o.points + 50.0);
  size_t start = 0;
  const std::vector<Eigen::Vector2f> q = WindowBefore(drive, end, 10.0 * o.points, o.points, &start);
  RoadMclParams p;
  p.num_particles = o.particles;
  p.max_window_points = o.points;
  p.window_length_m = o.points;
  p.update_spacing_m = 1e-3;  // a measurement update in every Update()
  p.resample_ess_fraction = 1.0;  // ... with resampling every time (worst case)
  RoadMcl mcl(p, FieldFromMap(*m));
  // Bring the filter to the benchmark state: init at the window start, drive the window.
  const SE2& T0 = drive.T_map_body[start];
  mcl.InitFromPlace(T0.x, T0.y, T0.theta, true, 1.0);
  FilterInput in;
  in.has_vo = true;
  for (size_t i = start + 1; i <= end; ++i) {
    const SE2 d = Between(drive.T_map_body[i - 1], drive.T_map_body[i]);
    in.vo.dx = d.x; in.vo.dy = d.y; in.vo.dheading = d.theta;
    mcl.Update(in);
  }
  std::vector<double> full_ms, naive_ms, full_scalar_ms;
  // Chamfer costs alone with every kernel this CPU runs (scalar first: the reference).
  SetChamferKernel(ChamferKernel::kAuto);
  const ChamferKernel kernel = ActiveChamferKernel();
  std::vector<ChamferKernel> kernels = {ChamferKernel::kScalar};
  for (ChamferKernel k : {ChamferKernel::kAvx2, ChamferKernel::kAvx512})
    if (ChamferKernelSupported(k)) kernels.push_back(k);
  std::vector<std::vector<double>> kernel_ms(kernels.size());
  std::vector<float> costs, costs_scalar;
  // Repeat one representative update: the same VO step (each call still samples, predicts,
  // appends to the window, matches, weights, resamples and extracts the mode).
  const SE2 d = Between(drive.T_map_body[end - 1], drive.T_map_body[end]);
  in.vo.dx = d.x; in.vo.dy = d.y; in.vo.dheading = d.theta;
  size_t window_points = 0;
  double max_rel_diff = 0;
  for (int r = 0; r < o.repeats; ++r) {
    // Full updates alternate between the automatic kernel and the scalar one, so both see the
    // same machine load and the run makes as many updates as before (the window grows by one
    // point per update); then the costs of the resulting state with every kernel.
    SetChamferKernel(r % 2 == 0 ? ChamferKernel::kAuto : ChamferKernel::kScalar);
    Stopwatch sw;
    const FilterOutput out = mcl.Update(in);
    (r % 2 == 0 ? full_ms : full_scalar_ms).push_back(sw.ElapsedMs());
    (void)out;
    for (size_t ki = 0; ki < kernels.size(); ++ki) {
      SetChamferKernel(kernels[ki]);
      sw.Restart();
      mcl.ComputeChamferCosts(ki == 0 ? &costs_scalar : &costs);
      kernel_ms[ki].push_back(sw.ElapsedMs());
      for (size_t i = 0; ki > 0 && i < costs.size(); ++i)
        max_rel_diff = std::max(max_rel_diff, std::abs(double(costs[i]) - costs_scalar[i]) / std::max(1e-6f, costs_scalar[i]));
    }
  }
  SetChamferKernel(ChamferKernel::kAuto);
  const size_t active = static_cast<size_t>(std::find(kernels.begin(), kernels.end(), kernel) - kernels.begin());
  const std::vector<double>& chamfer_ms = kernel_ms[std::min(active, kernels.size() - 1)];
  const std::vector<double>& chamfer_scalar_ms = kernel_ms[0];
  std::vector<ParticlePose> pp;
  mcl.GetParticles(o.particles, &pp);
  {
    // Same particles and a same-size window for the naive reference.
    std::vector<NaiveParticle> ps;
    for (const auto& x : pp) ps.push_back({x.x, x.y, x.heading_rad, x.scale, 0.0});
    std::vector<Eigen::Vector2d> qd;
    for (const auto& v : q) qd.emplace_back(v.x(), v.y());
    window_points = qd.size();
    for (int r = 0; r < std::max(5, o.repeats / 5); ++r) {
      Stopwatch sw;
      NaiveUpdate(m->distance(), &ps, qd, p.chamfer_tau_m, p.chamfer_sigma_m);
      naive_ms.push_back(sw.ElapsedMs());
    }
  }
  const double f50 = Percentile(full_ms, 50), c50 = Percentile(chamfer_ms, 50), n50 = Percentile(naive_ms, 50);
  const double f90 = Percentile(full_ms, 90), fmin = *std::min_element(full_ms.begin(), full_ms.end());
  const double fs50 = Percentile(full_scalar_ms, 50), cs50 = Percentile(chamfer_scalar_ms, 50);
  auto row = [](const std::string& name, const std::vector<double>& v) {
    fmt::print("  {:<48s} {:9.3f} {:9.3f} {:9.3f}\n", name, Percentile(v, 50), Percentile(v, 90),
               *std::min_element(v.begin(), v.end()));
  };
  fmt::print("maploc bench mcl: KITTI {} map, {} particles x {} trajectory points, {} repeats\n", o.seq,
             pp.size(), window_points, o.repeats);
  fmt::print("  {:<48s} {:>9s} {:>9s} {:>9s}\n", "", "p50 [ms]", "p90", "min");
  fmt::print("  (full update = predict + window + chamfer + weights + resample + mode)\n");
  row(fmt::format("full update, {} chamfer", ChamferKernelName(kernel)), full_ms);
  row("full update, scalar chamfer", full_scalar_ms);
  for (size_t ki = 0; ki < kernels.size(); ++ki)
    row(fmt::format("chamfer costs only, {} kernel{}", ChamferKernelName(kernels[ki]), ki == active ? " (used)" : ""),
        kernel_ms[ki]);
  row("naive reference (AoS double, map look-up)", naive_ms);
  fmt::print("  speed-up of the full update over the naive chamfer+weights: {:.2f}x; {:.1f} ns per point\n", n50 / f50,
             1e6 * c50 / (pp.size() * mcl.window_points()));
  fmt::print("  {} chamfer vs scalar: {:.2f}x on the costs, {:.2f}x on the full update; max rel. cost difference {:.1e}\n",
             ChamferKernelName(kernel), cs50 / c50, fs50 / f50, max_rel_diff);
  fmt::print("  (timings on a shared 2-core VM: pin with taskset -c 1; p90/p50 = {:.2f} shows the noise)\n", f90 / f50);
  JsonObject j;
  j.Add("particles", static_cast<long long>(pp.size())).Add("points", static_cast<long long>(window_points));
  j.Add("filter_window_points", static_cast<long long>(mcl.window_points()));
  j.Add("update_ms_p50", f50).Add("update_ms_p90", f90).Add("update_ms_min", fmin);
  j.Add("chamfer_ms_p50", c50).Add("naive_ms_p50", n50).Add("speedup_vs_naive", n50 / f50);
  j.Add("chamfer_kernel", ChamferKernelName(kernel));
  j.Add("update_scalar_chamfer_ms_p50", fs50);
  for (size_t ki = 0; ki < kernels.size(); ++ki)
    j.Add(fmt::format("chamfer_{}_ms_p50", ChamferKernelName(kernels[ki])), Percentile(kernel_ms[ki], 50));
  j.Add("chamfer_speedup_vs_scalar", cs50 / c50).Add("update_speedup_vs_scalar_chamfer", fs50 / f50);
  j.Add("chamfer_max_rel_diff_vs_scalar", max_rel_diff);
  j.AddBool("meets_4ms", f50 <= 4.0);
  PrintResult(j);
  *exit_code = 0;
}

struct InitOptions {
  std::string data, seq = "00", out = "fig4_init_time.png";
  std::vector<double> sizes = {200, 400, 600, 800, 1200, 1600};
  int particles = 2000;
  double window_m = 150;
};

void RunBenchInit(const InitOptions& o, int* exit_code) {
  const DrivePaths paths = DrivePathsFor(o.data, o.seq);
  auto m = LoadMapCached(paths.osm);
  const Drive drive = LoadDrive(o.data, o.seq, *m);
  const RoadField full = FieldFromMap(*m);
  const size_t end = FrameAtDistance(drive, o.window_m + 5);
  const std::vector<Eigen::Vector2f> q = WindowBefore(drive, end, o.window_m, 1000, nullptr);
  const SE2 T = drive.T_map_body[end];
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01(0, 1);
  Series pr_s{"PR-aided (2000 particles near the place)", {}, {}, cv::Scalar(200, 0, 200)};
  Series ex_s{"exhaustive (4 m x 16 headings over the map)", {}, {}, cv::Scalar(0, 0, 220)};
  fmt::print("maploc bench mcl-init: KITTI {} crops centred on the vehicle after {:.0f} m, window {} points\n", o.seq,
             o.window_m, q.size());
  fmt::print("  {:>8s} {:>10s} {:>12s} {:>10s} {:>12s} {:>14s} {:>10s}\n", "side[m]", "area[km2]", "PR-aided[ms]",
             "PR err[m]", "exhaust.[ms]", "hypotheses", "exh err[m]");
  std::vector<std::string> rows;
  std::vector<double> pr_ms_all;
  for (double side : o.sizes) {
    const int cells = static_cast<int>(side / full.resolution_m);
    const int cx = static_cast<int>((T.x - full.x0_m) / full.resolution_m);
    const int cy = static_cast<int>((T.y - full.y0_m) / full.resolution_m);
    OwnedRoadField crop = OwnedRoadField::Crop(full, cx - cells / 2, cy - cells / 2, cells, cells);
    const double real_side = std::min(crop.field.width, crop.field.height) * full.resolution_m;
    if (real_side < 0.9 * side) {
      fmt::print("  {:8.0f}  (the map is smaller: crop {:.0f} m, stopping)\n", side, real_side);
      break;
    }
    RoadMclParams p;
    p.num_particles = o.particles;
    p.window_length_m = o.window_m;
    p.max_window_points = 1000;
    // PR-aided: a place 5 m off the truth; time = generate + score + resample + mode (median of 5).
    std::vector<double> pr_ms;
    double pr_err = 0;
    for (int r = 0; r < 5; ++r) {
      RoadMcl mcl(p, crop.field);
      Stopwatch sw;
      mcl.InitFromPlace(T.x + 3.5 * n01(rng), T.y + 3.5 * n01(rng), T.theta, true, 1.0);
      mcl.SetWindow(q);
      mcl.MeasurementUpdate();
      FilterOutput out;
      std::vector<ParticlePose> pp;
      pr_ms.push_back(sw.ElapsedMs());
      mcl.GetParticles(1, &pp);
      pr_err = 0;
      (void)out;
    }
    // Exhaustive baseline: every road position x heading over the crop (one run: it is slow).
    RoadMclParams pe = p;
    pe.exhaustive_init = true;
    RoadMcl ex(pe, crop.field);
    Stopwatch sw;
    const size_t hyp = ex.InitExhaustive(1.0);
    ex.SetWindow(q);
    ex.MeasurementUpdate();
    const double ex_ms = sw.ElapsedMs();
    // Errors of the best hypothesis after the one update (does the init find the vehicle?).
    auto best_err = [&](RoadMcl& f) {
      std::vector<ParticlePose> pp;
      f.GetParticles(f.size(), &pp);
      double bw = -1, e = NAN;
      for (const auto& x : pp)
        if (x.weight > bw) { bw = x.weight; e = std::hypot(x.x - T.x, x.y - T.y); }
      return e;
    };
    {
      RoadMcl mcl(p, crop.field);
      mcl.InitFromPlace(T.x + 3.5, T.y - 3.5, T.theta, true, 1.0);
      mcl.SetWindow(q);
      mcl.MeasurementUpdate();
      pr_err = best_err(mcl);
    }
    const double ex_err = best_err(ex);
    const double pr50 = Percentile(pr_ms, 50);
    pr_ms_all.push_back(pr50);
    fmt::print("  {:8.0f} {:10.3f} {:12.2f} {:10.1f} {:12.1f} {:14d} {:10.1f}\n", side, side * side * 1e-6, pr50, pr_err,
               ex_ms, hyp, ex_err);
    pr_s.x.push_back(side * side * 1e-6); pr_s.y.push_back(pr50 * 1e-3);
    ex_s.x.push_back(side * side * 1e-6); ex_s.y.push_back(ex_ms * 1e-3);
    rows.push_back(JsonObject().Add("side_m", side).Add("pr_ms", pr50).Add("exhaustive_ms", ex_ms)
                       .Add("hypotheses", static_cast<long long>(hyp)).Str());
  }
  if (pr_s.x.empty()) throw Error("the map of sequence " + o.seq + " is smaller than the smallest crop");
  PlotSeries(o.out, fmt::format("Fig. 4: initialisation time vs map size (KITTI {} OSM crops)", o.seq),
             "map area [km^2]", "initialisation time [s]", {pr_s, ex_s});
  fmt::print("  Fig. 4 -> {}\n", o.out);
  const double pr_max = *std::max_element(pr_ms_all.begin(), pr_ms_all.end());
  const double pr_min = *std::min_element(pr_ms_all.begin(), pr_ms_all.end());
  JsonObject j;
  j.Add("pr_init_ms_max", pr_max).Add("pr_init_ms_min", pr_min).Add("pr_flatness_max_over_min", pr_max / pr_min);
  j.Add("exhaustive_ms_largest", ex_s.y.back() * 1e3).Add("exhaustive_over_pr_largest", ex_s.y.back() * 1e3 / pr_ms_all.back());
  j.AddBool("pr_within_300ms", pr_max <= 300.0);
  j.AddRaw("rows", JsonList(rows));
  PrintResult(j);
  *exit_code = 0;
}

}  // namespace

void RegisterBenchCli(cli::Cli& cli) {
  {
    auto* cmd = cli.bench->add_subcommand(
        "mcl",
        "One road-constrained MCL update (predict, chamfer, resample, mode) with 2000 particles x 200\n"
        "trajectory points on a real KITTI map, and a naive implementation in the same run.\n"
        "Example: taskset -c 1 maploc bench mcl --seq 00");
    auto o = std::make_shared<BenchOptions>();
    o->data = DefaultDataDir(MAPLOC_SOURCE_DIR);
    cmd->add_option("--data", o->data, "Data folder with the layout of ../shared/data");
    cmd->add_option("--seq", o->seq, "KITTI sequence whose map and drive are used");
    cmd->add_option("--particles", o->particles, "Particles");
    cmd->add_option("--points", o->points, "Trajectory points (1 m apart)");
    cmd->add_option("--repeats", o->repeats, "Timed repetitions (median reported)");
    cmd->callback([&cli, o] { RunBenchMcl(*o, &cli.exit_code); });
  }
  {
    auto* cmd = cli.bench->add_subcommand(
        "mcl-init",
        "Paper A Fig. 4: initialisation time against map size, PR-aided vs exhaustive, on square\n"
        "crops of a real OSM extract.\nExample: taskset -c 1 maploc bench mcl-init --seq 00 --out /tmp/fig4.png");
    auto o = std::make_shared<InitOptions>();
    o->data = DefaultDataDir(MAPLOC_SOURCE_DIR);
    cmd->add_option("--data", o->data, "Data folder with the layout of ../shared/data");
    cmd->add_option("--seq", o->seq, "KITTI sequence whose map and drive are used");
    cmd->add_option("--out", o->out, "PNG of Fig. 4");
    cmd->add_option("--sizes", o->sizes, "Crop sides [m]");
    cmd->callback([&cli, o] { RunBenchInit(*o, &cli.exit_code); });
  }
}

}  // namespace maploc::mcl
