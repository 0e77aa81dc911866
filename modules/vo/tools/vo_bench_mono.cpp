// `maploc bench vo --mono`: monocular VO on the left images against ground truth. Rotation and
// translation direction are observable from one camera; the scale is not, so it is reported as
// the ground-plane estimate against the true per-frame distance (scale drift).
#include <algorithm>
#include <cstdio>
#include <map>

#include <fmt/format.h>
#include <opencv2/core/utility.hpp>

#include "bench_common.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/stopwatch.hpp"
#include "maploc/common/time.hpp"
#include "maploc/vo/mono_odometry.hpp"
#include "maploc/eval/plot.hpp"
#include "maploc/eval/trajectory_io.hpp"

namespace maploc::vo {

int RunMonoBench(const BenchOptions& o) {
  if (!o.anchor_viso2.empty()) throw Error("--anchor-viso2 runs stereo LIBVISO2: drop --mono");
  const BenchInput in = LoadBenchInput(o, false);
  cv::setNumThreads(1);
  const size_t n = in.left.size();
  MonoParams params;
  params.camera_height_m = o.camera_height_m;
  ApplySets(o.set, &params.tracking);
  std::vector<double> times_ms, cpu_ms;
  std::vector<Motion> motions;
  for (int rep = 0; rep < o.repeats; ++rep) {
    MonoOdometry vo(in.camera, params);
    for (size_t i = 0; i < n; ++i) {
      Stopwatch sw;
      const double c0 = ThreadCpuNowMs();
      Motion m = vo.Process(in.left[i], in.utime[i]);
      const double ms = sw.ElapsedMs(), cpu = ThreadCpuNowMs() - c0;
      if (i == 0) continue;
      times_ms.push_back(ms);
      cpu_ms.push_back(cpu);
      if (rep == 0) motions.push_back(m);
    }
  }
  std::map<std::string, int> status_count;
  for (const auto& m : motions) ++status_count[StatusName(m.status)];
  std::printf("maploc bench vo (mono): %s\n", in.seq.dir.c_str());
  std::printf("  frames %zu, image %dx%d, repeats %d, camera height %.2f m\n", n, in.size.width, in.size.height, o.repeats,
              o.camera_height_m);
  std::printf("  status: ok %d, degraded %d, lost %d\n", status_count["ok"], status_count["degraded"], status_count["lost"]);
  PrintTiming("wall time per frame", times_ms);
  PrintTiming("CPU time per frame", cpu_ms);
  JsonObject r;
  r.Add("mode", "mono").Add("frames", static_cast<int>(n)).Add("width", in.size.width).Add("height", in.size.height);
  r.Add("median_ms", Percentile(times_ms, 50)).Add("p99_ms", Percentile(times_ms, 99));
  r.Add("cpu_median_ms", Percentile(cpu_ms, 50)).Add("lost", status_count["lost"]);

  // Trajectory with the ground-plane scale (the last valid one when a frame has none).
  Trajectory est{Eigen::Isometry3d::Identity()};
  double scale = 0.0;
  std::vector<double> dir_err_deg, scale_ratio, rot_err_deg;
  for (size_t i = 0; i < motions.size(); ++i) {
    const auto& m = motions[i];
    if (m.ground_scale > 0) scale = m.ground_scale;
    Eigen::Isometry3d d = m.T_prev_cur;
    if (m.status == Status::kLost) d = Eigen::Isometry3d::Identity();
    d.translation() *= scale;
    est.push_back(est.back() * d);
    if (in.gt.empty()) continue;
    const Eigen::Isometry3d dg = in.gt[i].inverse() * in.gt[i + 1];
    rot_err_deg.push_back(Eigen::AngleAxisd(m.T_prev_cur.linear().transpose() * dg.linear()).angle() * 180 / M_PI);
    const double tg = dg.translation().norm();
    if (m.status != Status::kLost && tg > 0.1) {
      const double c = std::clamp(m.T_prev_cur.translation().normalized().dot(dg.translation() / tg), -1.0, 1.0);
      dir_err_deg.push_back(std::acos(c) * 180 / M_PI);
      if (m.ground_scale > 0) scale_ratio.push_back(m.ground_scale / tg);
    }
  }
  std::string caption = fmt::format("mono VO (ground-plane scale, h = {:.2f} m), {} frames", o.camera_height_m, n);
  if (!in.gt.empty()) {
    const auto d = EvaluateDrift(est, in.gt);
    std::printf("  rotation: end error %.3f deg (%.5f deg/m), per frame median %.4f deg\n", d.end_rotation_deg,
                d.end_rotation_deg / d.path_length_m, Percentile(rot_err_deg, 50));
    if (!dir_err_deg.empty())
      std::printf("  translation direction error: median %.3f deg, p90 %.3f deg\n", Percentile(dir_err_deg, 50),
                  Percentile(dir_err_deg, 90));
    if (!scale_ratio.empty())
      std::printf("  ground-plane scale / true distance: median %.3f, p10 %.3f, p90 %.3f (%zu of %zu frames)\n",
                  Percentile(scale_ratio, 50), Percentile(scale_ratio, 10), Percentile(scale_ratio, 90),
                  scale_ratio.size(), motions.size());
    const double len_est = PathLength(est).back();
    std::printf("  scaled trajectory: path %.2f m vs %.2f m true (scale drift %+.2f %%), end-point drift %.2f %%\n", len_est,
                d.path_length_m, 100.0 * (len_est / d.path_length_m - 1.0), d.drift_pct);
    r.Add("drift_pct", d.drift_pct).Add("path_length_m", d.path_length_m).Add("path_length_est_m", len_est);
    r.Add("scale_drift_pct", 100.0 * (len_est / d.path_length_m - 1.0));
    r.Add("rot_end_deg", d.end_rotation_deg).Add("rot_deg_per_m", d.end_rotation_deg / d.path_length_m);
    if (!dir_err_deg.empty()) r.Add("dir_err_median_deg", Percentile(dir_err_deg, 50));
    if (!scale_ratio.empty())
      r.Add("scale_ratio_median", Percentile(scale_ratio, 50)).Add("scale_ratio_p10", Percentile(scale_ratio, 10))
          .Add("scale_ratio_p90", Percentile(scale_ratio, 90));
    r.Add("scale_frames", static_cast<int>(scale_ratio.size()));
    caption += fmt::format(": drift {:.1f} %", d.drift_pct);
  }
  if (!o.out.empty()) {
    WriteKittiTrajectory(o.out, est);
    std::vector<double> ts;
    for (auto u : in.utime) ts.push_back(u * 1e-6);
    WriteTumTrajectory(TumPathFor(o.out), ts, est);
    std::printf("  trajectory: %s (KITTI), %s (TUM)\n", o.out.c_str(), TumPathFor(o.out).c_str());
  }
  if (!o.plot.empty()) {
    PlotTrajectories(o.plot, est, in.gt, caption);
    std::printf("  plot: %s\n", o.plot.c_str());
  }
  PrintResult(r);
  return 0;
}

}  // namespace maploc::vo
