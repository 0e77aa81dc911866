// `maploc bench graph-online`: the online graph builder over a whole KITTI drive at 2 Hz.
//
// Ground truth: the official KITTI poses of the sequence (projected to the ground plane).
// Odometry: a real VO trajectory of the same drive when given (--odometry, e.g. the S-PTAM
// reference result), else GT deltas with an error model. Global poses: the filter is not run
// here (no POSE_MCL producer on this branch), so they are simulated as ground truth plus an
// AR(1) error (sigma, correlation time tau) as a localisation filter's error is correlated in
// time. Landmarks: simulated points along the road, observed within a range, half of them
// surveyed map features. What this measures is the back end: the step time at the chosen rate
// for the whole drive, the graph size, and the smoothed error next to the simulated filter's.
#include "bench_online.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include "maploc/common/error.hpp"
#include "maploc/common/kitti.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/time.hpp"
#include "maploc/graph/builder.hpp"

namespace maploc::graph {
namespace {

namespace fs = std::filesystem;

/// KITTI cam0 pose -> planar vehicle pose: x = z_cam (forward), y = -x_cam (left).
SE2 Planar(const kitti::Pose34& P) {
  const double heading = std::atan2(-P(0, 2), P(2, 2));
  return SE2(P(2, 3), -P(0, 3), heading);
}

struct Landmark {
  Eigen::Vector2d p;
  bool surveyed;
};

}  // namespace

int RunBenchGraphOnline(const OnlineBenchArgs& a) {
  const std::string gt_path = a.data_dir + "/kitti_odometry_ground_truth/poses/" + a.seq + ".txt";
  if (!fs::exists(gt_path)) throw Error(gt_path + ": KITTI ground truth not found (set --data)");
  const auto gt34 = kitti::ReadPoses(gt_path);
  std::vector<SE2> truth;
  for (const auto& P : gt34) truth.push_back(Planar(P));
  std::vector<SE2> vo_traj;
  if (!a.odometry.empty()) {
    const auto vo34 = kitti::ReadPoses(a.odometry);
    if (vo34.size() != gt34.size()) {
      throw Error(a.odometry + ": " + std::to_string(vo34.size()) + " poses, expected " +
                  std::to_string(gt34.size()) + " (one per ground-truth frame)");
    }
    for (const auto& P : vo34) vo_traj.push_back(Planar(P));
  }
  int frames = static_cast<int>(truth.size());
  if (a.max_frames > 0) frames = std::min(frames, a.max_frames);
  if (!(a.rate_hz > 0 && a.rate_hz <= 10)) throw Error("--rate must be in (0, 10] Hz");
  const int frames_per_step = std::max(1, static_cast<int>(std::lround(10.0 / a.rate_hz)));

  std::mt19937 rng(a.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  // Landmarks every ~landmark_spacing m of road, 4-10 m to either side.
  std::vector<Landmark> lms;
  double since = 0.0;
  for (int k = 1; k < frames; ++k) {
    since += (truth[k].translation() - truth[k - 1].translation()).norm();
    if (since < a.landmark_spacing_m) continue;
    since = 0.0;
    const double side = (u01(rng) < 0.5 ? -1.0 : 1.0) * (4.0 + 6.0 * u01(rng));
    lms.push_back({truth[k] * Eigen::Vector2d(0.0, side), u01(rng) < 0.5});
  }
  std::vector<MapFeature> features;
  for (size_t j = 0; j < lms.size(); ++j) {
    if (!lms[j].surveyed) continue;
    MapFeature f;
    f.id = static_cast<int32_t>(j);
    f.p_map = lms[j].p;
    f.cov_m2 = 0.01 * Eigen::Matrix2d::Identity();
    f.cov_known = true;
    features.push_back(f);
  }
  BuilderParams bp;
  bp.max_solve_ms = a.budget_ms;
  bp.window_keyframes = a.window;
  GraphBuilder builder(bp, std::make_shared<PointFeatureMap>(features));

  const double dt = 0.1;
  const double phi = std::exp(-dt / a.mcl_tau_s);  // AR(1) coefficient of the filter's error
  Eigen::Vector3d mcl_err(0, 0, 0);
  SE2 T_odom;
  std::vector<double> step_ms;
  int budget_hits = 0;
  double se_smoothed = 0, se_mcl = 0;
  int n_eval = 0;
  Summary last;
  for (int k = 0; k < frames; ++k) {
    const int64_t utime = 1'300'000'000'000'000 + int64_t{k} * 100'000;
    Stopwatch step;
    OdometryIncrement o;
    o.utime = utime;
    SE2 T_prev_cur;
    if (k > 0) {
      if (!vo_traj.empty()) {
        T_prev_cur = Between(vo_traj[k - 1], vo_traj[k]);
      } else {
        const SE2 d = Between(truth[k - 1], truth[k]);
        const double dist = std::hypot(d.x, d.y);
        T_prev_cur = SE2(d.x * (1.0 + 0.01 * n01(rng)), d.y + 0.005 * dist * n01(rng),
                         d.theta + 1e-4 * dist * n01(rng));
      }
    }
    o.set_T_prev_cur(T_prev_cur);
    const double dist = std::hypot(T_prev_cur.x, T_prev_cur.y);
    // 1 % of the step in translation, 0.01 deg/m in heading (a stereo VO's error level).
    o.cov = Eigen::Vector3d(std::pow(0.01 * dist + 0.002, 2), std::pow(0.01 * dist + 0.002, 2),
                            std::pow(1.7e-4 * dist + 1e-4, 2)).asDiagonal();
    T_odom = T_odom * T_prev_cur;
    o.T_odom_body = T_odom;
    builder.AddOdometry(o);

    const double s_xy = a.mcl_sigma_m, s_th = a.mcl_sigma_deg * M_PI / 180.0;
    const double q = std::sqrt(1.0 - phi * phi);
    mcl_err = phi * mcl_err + q * Eigen::Vector3d(s_xy * n01(rng), s_xy * n01(rng), s_th * n01(rng));
    const SE2& Tt = truth[k];
    GlobalPoseInput g;
    g.utime = utime;
    g.valid = true;
    g.T_map_body = SE2(Tt.x + mcl_err.x(), Tt.y + mcl_err.y(), Tt.theta + mcl_err.z());
    g.cov = Eigen::Vector3d(s_xy * s_xy, s_xy * s_xy, s_th * s_th).asDiagonal();
    builder.AddGlobalPose(g);

    TracksInput tr;
    tr.utime = utime;
    for (size_t j = 0; j < lms.size(); ++j) {
      const Eigen::Vector2d p_body = Tt.Inverse() * lms[j].p;
      if (p_body.norm() > a.landmark_range_m || p_body.x() < 0.0) continue;  // ahead, in range
      TrackObservation t;
      t.track_id = static_cast<int32_t>(j);
      const double sigma = 0.1 + 0.01 * p_body.norm();
      t.p_odom = T_odom * (p_body + Eigen::Vector2d(sigma * n01(rng), sigma * n01(rng)));
      t.cov = sigma * sigma * Eigen::Matrix2d::Identity();
      t.observed = true;
      tr.tracks.push_back(t);
    }
    builder.AddTracks(tr);
    if (k % frames_per_step == frames_per_step - 1) {
      last = builder.Optimize();
      if (last.termination == Termination::kTimeBudget) ++budget_hits;
      step_ms.push_back(step.ElapsedMs());
      const SmoothedPose sp = builder.Smoothed();
      if (sp.valid && k > 100) {
        se_smoothed += (sp.T_map_body.translation() - Tt.translation()).squaredNorm();
        se_mcl += (g.T_map_body.translation() - Tt.translation()).squaredNorm();
        ++n_eval;
      }
    }
  }
  const BuilderCounters& c = builder.counters();
  const double rms_s = std::sqrt(se_smoothed / std::max(1, n_eval));
  const double rms_m = std::sqrt(se_mcl / std::max(1, n_eval));
  std::printf("bench graph-online: KITTI %s, %d frames, odometry %s, simulated filter error sigma %.2f m / %.2f deg "
              "(AR(1), tau %.1f s), %zu landmarks (%zu surveyed), %.1f Hz, budget %.0f ms, window %d keyframes\n",
              a.seq.c_str(), frames, a.odometry.empty() ? "GT + 1% error model" : a.odometry.c_str(), a.mcl_sigma_m,
              a.mcl_sigma_deg, a.mcl_tau_s, lms.size(), features.size(), a.rate_hz, a.budget_ms, a.window);
  std::printf("  steps %zu   step time p50 %.2f ms   p99 %.2f ms   max %.2f ms   budget hits %d\n", step_ms.size(),
              Percentile(step_ms, 50), Percentile(step_ms, 99), Percentile(step_ms, 100), budget_hits);
  std::printf("  graph at the end: %d poses, %d landmarks, %zu edges (last solve: %d unknowns, %d iterations)\n",
              builder.graph().num_poses(), builder.graph().num_points(), builder.graph().edges().size(),
              last.num_unknowns, last.iterations);
  std::printf("  position RMS vs ground truth: smoothed %.3f m   filter (simulated) %.3f m   ratio %.3f\n", rms_s, rms_m,
              rms_s / rms_m);
  std::printf("  priors %lld (gated %lld)   landmark edges %lld   landmarks fixed on features %lld   bad input %lld\n",
              static_cast<long long>(c.priors_added), static_cast<long long>(c.priors_gated),
              static_cast<long long>(c.landmark_edges), static_cast<long long>(c.landmarks_fixed),
              static_cast<long long>(c.bad_input));
  JsonObject r;
  r.Add("seq", a.seq)
      .Add("frames", frames)
      .Add("odometry", a.odometry.empty() ? std::string("model") : fs::path(a.odometry).filename().string())
      .Add("rate_hz", a.rate_hz)
      .Add("budget_ms", a.budget_ms)
      .Add("steps", static_cast<long long>(step_ms.size()))
      .Add("step_ms_p50", Percentile(step_ms, 50))
      .Add("step_ms_p99", Percentile(step_ms, 99))
      .Add("step_ms_max", Percentile(step_ms, 100))
      .Add("budget_hits", budget_hits)
      .Add("poses", builder.graph().num_poses())
      .Add("landmarks", builder.graph().num_points())
      .Add("edges", static_cast<long long>(builder.graph().edges().size()))
      .Add("smoothed_rms_m", rms_s)
      .Add("filter_rms_m", rms_m)
      .Add("landmarks_fixed", static_cast<long long>(c.landmarks_fixed));
  PrintResult(r);
  return 0;
}

}  // namespace maploc::graph
