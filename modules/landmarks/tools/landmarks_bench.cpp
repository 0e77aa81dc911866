// `maploc bench landmarks`: step time of the tracker on simulated scans of a dense scene
// (default ~50 landmarks in view, ~30 detections per scan), optimal vs greedy association in
// the same run, plus tracking quality against the simulator's truth.
#include "landmarks_bench.hpp"

#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include <Eigen/LU>

#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/stopwatch.hpp"
#include "maploc/common/time.hpp"
#include "maploc/sim/landmark_simulator.hpp"
#include "maploc/landmarks/tracker.hpp"

namespace maploc::landmarks {
namespace {

struct RunStats {
  std::vector<double> step_us;  // all steps of all repeats (wall)
  std::vector<double> cpu_us;   // the same, thread CPU time
  std::vector<double> repeat_median_us;
  double mean_tracks = 0.0, mean_confirmed = 0.0, mean_detections = 0.0;
  double rmse_m = 0.0, mean_nees = 0.0;
  int false_confirmed = 0;
  double landmarks_confirmed_frac = 0.0;
};

RunStats RunTracker(const BenchOptions& opt, const SimParams& sp, const std::vector<SimScan>& scans,
                    size_t warmup, Association assoc, const std::vector<std::vector<Eigen::Vector2d>>& truth_odom) {
  RunStats st;
  TrackerParams tp;
  tp.association = assoc;
  tp.detection_prob = sp.detection_prob;
  tp.clutter_density = std::max(1e-4, sp.clutter_density);
  tp.max_range_m = sp.max_range_m;
  tp.min_range_m = sp.min_range_m;
  tp.half_fov_rad = sp.half_fov_rad;
  for (int rep = 0; rep < opt.repeats; ++rep) {
    Tracker tracker(tp);
    std::vector<double> rep_us;
    rep_us.reserve(scans.size());
    std::map<int32_t, std::map<int, int>> origin_counts;
    double se = 0.0, nees = 0.0, sum_tracks = 0.0, sum_conf = 0.0, sum_det = 0.0;
    long n_err = 0;
    std::set<int32_t> false_ids;
    std::set<int> confirmed_landmarks, seen_landmarks;
    for (size_t s = 0; s < scans.size(); ++s) {
      const ThreadCpuStopwatch cpu_sw;  // excludes preemption by other processes
      Stopwatch sw;
      const StepReport& r = tracker.Step(scans[s].obs, scans[s].motion);
      const double us = sw.ElapsedUs();
      const double cpu = cpu_sw.ElapsedUs();
      if (s < warmup) continue;  // the view fills up first
      st.cpu_us.push_back(cpu);
      rep_us.push_back(us);
      st.step_us.push_back(us);
      if (rep > 0) continue;  // quality from the first repeat (all repeats are identical)
      sum_tracks += r.num_tracks;
      sum_conf += r.num_confirmed;
      sum_det += r.num_detections;
      for (size_t i = 0; i < r.detection_track_id.size(); ++i) {
        if (r.detection_track_id[i] >= 0) origin_counts[r.detection_track_id[i]][scans[s].origin[i]]++;
        if (scans[s].origin[i] >= 0) seen_landmarks.insert(scans[s].origin[i]);
      }
      for (const Track& t : tracker.tracks()) {
        if (!t.confirmed) continue;
        int best = -2, best_n = 0;
        for (const auto& [o, n] : origin_counts[t.id]) {
          if (n > best_n) best = o, best_n = n;
        }
        if (best == -1) {
          false_ids.insert(t.id);
          continue;
        }
        if (best < 0) continue;
        confirmed_landmarks.insert(best);
        const Eigen::Vector2d e = t.p_odom - truth_odom[s][best];
        se += e.squaredNorm();
        nees += e.dot(t.cov_odom.inverse() * e);
        ++n_err;
      }
    }
    st.repeat_median_us.push_back(Percentile(rep_us, 50));
    if (rep == 0) {
      const double n = static_cast<double>(scans.size() - warmup);
      st.mean_tracks = sum_tracks / n;
      st.mean_confirmed = sum_conf / n;
      st.mean_detections = sum_det / n;
      st.rmse_m = n_err > 0 ? std::sqrt(se / n_err) : NAN;
      st.mean_nees = n_err > 0 ? nees / n_err : NAN;
      st.false_confirmed = static_cast<int>(false_ids.size());
      st.landmarks_confirmed_frac =
          seen_landmarks.empty() ? NAN : static_cast<double>(confirmed_landmarks.size()) / seen_landmarks.size();
    }
  }
  return st;
}

}  // namespace

int RunLandmarksBench(const BenchOptions& opt) {
  if (opt.scans < 10) throw Error("--scans must be >= 10");
  if (opt.repeats < 1) throw Error("--repeats must be >= 1");
  if (!(opt.landmarks_in_view > 0) || !(opt.detections > opt.clutter) || opt.clutter < 0)
    throw Error("need --landmarks-in-view > 0 and --detections > --clutter >= 0");
  if (opt.pin_cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(opt.pin_cpu, &set);
    if (sched_setaffinity(0, sizeof(set), &set) != 0)
      throw Error("--pin-cpu " + std::to_string(opt.pin_cpu) + ": sched_setaffinity failed");
  }
  // Scene: landmarks along a corridor 3-20 m either side of the path, seen all round up to
  // 30 m. The number of landmarks is calibrated with a pilot run so that the mean count inside
  // the view matches --landmarks-in-view; P_D then gives the requested detections per scan.
  // The first `warmup` scans (the view filling up) are run but not measured.
  SimParams sp;
  sp.seed = opt.seed;
  const size_t warmup = static_cast<size_t>(std::ceil(sp.max_range_m / (sp.speed_mps * sp.scan_period_s)));
  const size_t total = warmup + static_cast<size_t>(opt.scans);
  sp.corridor_length_m = (total + warmup) * sp.speed_mps * sp.scan_period_s;
  sp.odo_sigma_xy_m = 0.01;
  sp.odo_sigma_heading_rad = 0.001;
  sp.clutter_density = opt.clutter / (M_PI * (sp.max_range_m * sp.max_range_m - sp.min_range_m * sp.min_range_m));
  auto mean_in_view = [&](const SimParams& p) {
    Simulator pilot(p);
    double sum = 0.0;
    for (size_t s = 0; s < total; ++s) {
      pilot.Next();
      if (s < warmup) continue;
      for (int k = 0; k < pilot.num_landmarks(); ++k) sum += pilot.LandmarkInView(k) ? 1 : 0;
    }
    return sum / opt.scans;
  };
  sp.num_landmarks = 1000;
  const double pilot_in_view = mean_in_view(sp);
  if (!(pilot_in_view > 0)) throw Error("simulated scene has no landmark in view");
  sp.num_landmarks = std::max(1, static_cast<int>(std::lround(sp.num_landmarks * opt.landmarks_in_view / pilot_in_view)));
  const double in_view = mean_in_view(sp);
  sp.detection_prob = std::min(0.99, (opt.detections - opt.clutter) / in_view);

  Simulator sim(sp);
  std::vector<SimScan> scans;
  std::vector<std::vector<Eigen::Vector2d>> truth;
  scans.reserve(total);
  for (size_t s = 0; s < total; ++s) {
    scans.push_back(sim.Next());
    std::vector<Eigen::Vector2d> t(sim.num_landmarks());
    for (int k = 0; k < sim.num_landmarks(); ++k) t[k] = sim.LandmarkInOdom(k);
    truth.push_back(std::move(t));
  }

  const RunStats hun = RunTracker(opt, sp, scans, warmup, Association::kHungarian, truth);
  const RunStats gre = RunTracker(opt, sp, scans, warmup, Association::kGreedy, truth);
  auto spread = [](const std::vector<double>& v) {  // max/min of the per-repeat medians
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    return *lo > 0 ? *hi / *lo : NAN;
  };
  const double hun_p50 = Percentile(hun.repeat_median_us, 50), gre_p50 = Percentile(gre.repeat_median_us, 50);

  std::printf("maploc bench landmarks: %d scans x %d repeats, seed %u, %d landmarks (%.1f in view), P_D %.2f, "
              "clutter %.1f/scan, pin %d\n",
              opt.scans, opt.repeats, opt.seed, sp.num_landmarks, in_view, sp.detection_prob, opt.clutter, opt.pin_cpu);
  std::printf("%-10s %8s %8s %8s %8s %8s %7s %7s %7s %8s %6s %6s %6s\n", "assoc", "p50_us", "p99_us", "max_us",
              "cpu_p99", "spread", "dets", "tracks", "conf", "rmse_m", "nees", "false", "found");
  for (const auto& [name, st] : {std::pair<const char*, const RunStats*>{"hungarian", &hun}, {"greedy", &gre}}) {
    std::printf("%-10s %8.1f %8.1f %8.1f %8.1f %8.2f %7.1f %7.1f %7.1f %8.3f %6.2f %6d %6.3f\n", name,
                Percentile(st->repeat_median_us, 50), Percentile(st->step_us, 99), Percentile(st->step_us, 100),
                Percentile(st->cpu_us, 99), spread(st->repeat_median_us), st->mean_detections, st->mean_tracks, st->mean_confirmed, st->rmse_m,
                st->mean_nees, st->false_confirmed, st->landmarks_confirmed_frac);
  }
  std::printf("hungarian / greedy median step time: %.2f (budget 10 ms per observation set)\n", hun_p50 / gre_p50);
  std::printf("wall p99/max include preemption by other processes; cpu_p99 is this thread's CPU time\n");

  JsonObject r;
  r.Add("bench", "landmarks")
      .Add("scans", opt.scans)
      .Add("repeats", opt.repeats)
      .Add("pin_cpu", opt.pin_cpu)
      .Add("landmarks_in_view", in_view)
      .Add("mean_detections", hun.mean_detections)
      .Add("mean_tracks", hun.mean_tracks)
      .Add("mean_confirmed", hun.mean_confirmed)
      .Add("step_p50_us", hun_p50)
      .Add("step_p99_us", Percentile(hun.step_us, 99))
      .Add("step_max_us", Percentile(hun.step_us, 100))
      .Add("step_cpu_p50_us", Percentile(hun.cpu_us, 50))
      .Add("step_cpu_p99_us", Percentile(hun.cpu_us, 99))
      .Add("step_cpu_max_us", Percentile(hun.cpu_us, 100))
      .Add("repeat_median_spread", spread(hun.repeat_median_us))
      .Add("greedy_step_p50_us", gre_p50)
      .Add("hungarian_over_greedy", hun_p50 / gre_p50)
      .Add("rmse_m", hun.rmse_m)
      .Add("mean_nees", hun.mean_nees)
      .Add("false_confirmed", hun.false_confirmed)
      .Add("greedy_false_confirmed", gre.false_confirmed)
      .Add("landmarks_confirmed_frac", hun.landmarks_confirmed_frac)
      .AddBool("within_budget", Percentile(hun.cpu_us, 99) <= 10000.0);
  PrintResult(r);
  return 0;
}

}  // namespace maploc::landmarks
