#include "vo_bench.hpp"

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <map>

#include <fmt/format.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_common.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/stopwatch.hpp"
#include "maploc/common/time.hpp"
#include "maploc/vo/planar.hpp"
#include "maploc/eval/plot.hpp"
#include "maploc/eval/trajectory_io.hpp"
#include "maploc/vo/stereo_odometry.hpp"
#include "viso2_anchor.hpp"

namespace maploc::vo {

BenchInput LoadBenchInput(const BenchOptions& o, bool need_right) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(o.kitti_dir))
    throw Error(fmt::format("{}: no such KITTI folder (pass --kitti DIR; the default is ../shared/data/"
                            "kitti_odometry_seq06_stereo_000000-000050)", o.kitti_dir));
  BenchInput in;
  in.seq = kitti::OpenSequence(o.kitti_dir);
  in.camera = o.camera_yaml.empty() ? CameraModelFromKitti(o.kitti_dir + "/calib.txt") : CameraModelFromYaml(o.camera_yaml);
  size_t n = in.seq.size();
  if (o.frames > 0) n = std::min(n, static_cast<size_t>(o.frames));
  if (n < 2) throw Error(fmt::format("{}: need at least 2 frames, have {}", o.kitti_dir, n));
  cv::Size target;
  if (!o.upscale.empty()) {
    int w = 0, h = 0;
    if (std::sscanf(o.upscale.c_str(), "%dx%d", &w, &h) != 2 || w < 64 || h < 64)
      throw Error(fmt::format("--upscale '{}': expected WxH, e.g. 1280x1024", o.upscale));
    target = cv::Size(w, h);
  }
  for (size_t i = 0; i < n; ++i) {
    for (int side = 0; side < (need_right ? 2 : 1); ++side) {
      const std::string& path = side == 0 ? in.seq.left_images[i] : in.seq.right_images[i];
      cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
      if (img.empty()) throw Error(fmt::format("{}: cannot read the image", path));
      if (!target.empty()) cv::resize(cv::Mat(img), img, target, 0, 0, cv::INTER_LINEAR);
      (side == 0 ? in.left : in.right).push_back(img);
    }
  }
  in.native = cv::imread(in.seq.left_images[0], cv::IMREAD_GRAYSCALE).size();
  if (!target.empty()) {
    CameraModel c = in.camera;
    c.width = in.native.width;
    c.height = in.native.height;
    in.camera = c.Resized(target.width, target.height);
  }
  in.size = in.left[0].size();
  for (size_t i = 0; i < n; ++i) {
    in.utime.push_back(static_cast<int64_t>(i < in.seq.times_s.size() ? in.seq.times_s[i] * 1e6 : i * 1e5));
    if (!in.seq.poses.empty()) in.gt.push_back(FromKittiPose(in.seq.poses.at(i)));
  }
  if (!in.gt.empty()) {
    const Eigen::Isometry3d g0 = in.gt.front().inverse();
    for (auto& g : in.gt) g = g0 * g;
  }
  return in;
}

void PrintTiming(const char* what, std::vector<double> v) {
  std::printf("  %-22s median %7.2f  p99 %7.2f  max %7.2f ms\n", what, Percentile(v, 50), Percentile(v, 99),
              *std::max_element(v.begin(), v.end()));
}

int RunVoBench(const BenchOptions& o) {
  const BenchInput in = LoadBenchInput(o, true);
  if (!o.anchor_viso2.empty()) CheckViso2Anchor(o, in);
  cv::setNumThreads(1);  // one core, as the acceptance asks (pin with taskset -c 1 as well)
  const size_t n = in.left.size();
  std::vector<double> times_ms, cpu_ms, t_pyr, t_track, t_detect, t_stereo, t_est;
  std::vector<Motion> motions;
  StereoParams params;
  ApplySets(o.set, &params);
  std::vector<double> n_features;
  for (int rep = 0; rep < o.repeats; ++rep) {
    StereoOdometry vo(in.camera, params);
    for (size_t i = 0; i < n; ++i) {
      Stopwatch sw;
      const double cpu0 = ThreadCpuNowMs();
      Motion m = vo.Process(in.left[i], in.right[i], in.utime[i]);
      const double ms = sw.ElapsedMs();
      const double cpu = ThreadCpuNowMs() - cpu0;
      if (i == 0) continue;  // the first frame only initialises
      times_ms.push_back(ms);
      cpu_ms.push_back(cpu);
      const auto& p = vo.profile();
      t_pyr.push_back(p.pyramid_ms);
      t_track.push_back(p.track_ms);
      t_detect.push_back(p.detect_ms);
      t_stereo.push_back(p.stereo_ms);
      t_est.push_back(p.estimate_ms);
      if (rep == 0) motions.push_back(m);
      n_features.push_back(m.features);
    }
  }
  Trajectory est{Eigen::Isometry3d::Identity()};
  PlanarIntegrator planar;
  std::map<std::string, int> status_count;
  std::vector<double> inliers;
  for (const auto& m : motions) {
    est.push_back(est.back() * m.T_prev_cur);
    planar.Add(ToPlanar(m.T_prev_cur, m.covariance));
    ++status_count[StatusName(m.status)];
    inliers.push_back(m.inliers);
  }
  std::printf("maploc bench vo (stereo): %s\n", in.seq.dir.c_str());
  std::printf("  frames %zu, image %dx%d%s, repeats %d, OpenCV threads 1\n", n, in.size.width, in.size.height,
              o.upscale.empty() ? "" : fmt::format(" (upscaled from {}x{})", in.native.width, in.native.height).c_str(),
              o.repeats);
  std::printf("  status: ok %d, degraded %d, lost %d; inliers median %.0f (min %.0f)\n", status_count["ok"],
              status_count["degraded"], status_count["lost"], Percentile(inliers, 50),
              *std::min_element(inliers.begin(), inliers.end()));
  std::printf("  features per frame: median %.0f; matches median %.0f\n", Percentile(n_features, 50),
              [&] { std::vector<double> v; for (auto& m : motions) v.push_back(m.matches); return Percentile(v, 50); }());
  PrintTiming("wall time per frame", times_ms);
  PrintTiming("CPU time per frame", cpu_ms);
  PrintTiming("  pyramids (CPU)", t_pyr);
  PrintTiming("  temporal LK", t_track);
  PrintTiming("  FAST + buckets", t_detect);
  PrintTiming("  stereo LK", t_stereo);
  PrintTiming("  RANSAC + GN", t_est);
  std::printf("  planar odometry: x %.2f m  y %.2f m  heading %.2f deg  path %.2f m\n", planar.pose().x, planar.pose().y,
              planar.pose().theta * 180 / M_PI, planar.distance_m());

  JsonObject r;
  r.Add("mode", "stereo").Add("frames", static_cast<int>(n)).Add("width", in.size.width).Add("height", in.size.height);
  r.Add("median_ms", Percentile(times_ms, 50)).Add("p99_ms", Percentile(times_ms, 99));
  r.Add("max_ms", *std::max_element(times_ms.begin(), times_ms.end()));
  r.Add("cpu_median_ms", Percentile(cpu_ms, 50)).Add("cpu_p99_ms", Percentile(cpu_ms, 99));
  r.Add("lost", status_count["lost"]).Add("degraded", status_count["degraded"]);
  r.Add("inliers_median", Percentile(inliers, 50));
  std::string caption = fmt::format("stereo VO, {} frames", n);
  if (!in.gt.empty()) {
    const auto d = EvaluateDrift(est, in.gt);
    std::printf("  drift: end-point error %.3f m over %.2f m = %.3f %%, end rotation error %.3f deg\n", d.end_error_m,
                d.path_length_m, d.drift_pct, d.end_rotation_deg);
    std::printf("  drift per 10 m:");
    for (const auto& [dist, pct] : d.per_10m) std::printf("  %.0fm %.2f%%", dist, pct);
    std::printf("\n");
    // Per-frame comparison with the ground-truth relative motion: scale ratio and rotation error.
    std::vector<double> scale_ratio, rot_err_deg;
    for (size_t i = 1; i < est.size(); ++i) {
      const Eigen::Isometry3d dg = in.gt[i - 1].inverse() * in.gt[i], de = motions[i - 1].T_prev_cur;
      if (dg.translation().norm() > 0.1) scale_ratio.push_back(de.translation().norm() / dg.translation().norm());
      rot_err_deg.push_back(Eigen::AngleAxisd(de.linear().transpose() * dg.linear()).angle() * 180 / M_PI);
    }
    std::printf("  per frame vs ground truth: |t| ratio median %.4f (p10 %.4f, p90 %.4f); rotation error median %.4f deg\n",
                Percentile(scale_ratio, 50), Percentile(scale_ratio, 10), Percentile(scale_ratio, 90),
                Percentile(rot_err_deg, 50));
    r.Add("scale_ratio_median", Percentile(scale_ratio, 50));
    const auto seg = KittiSegmentErrors(est, in.gt);
    if (seg.segments > 0)
      std::printf("  KITTI metric (%d segments of 100-800 m): t_rel %.3f %%  r_rel %.5f deg/m\n", seg.segments,
                  seg.t_rel_pct, seg.r_rel_deg_per_m);
    else
      std::printf("  KITTI metric: run shorter than 100 m, not evaluated\n");
    r.Add("drift_pct", d.drift_pct).Add("end_error_m", d.end_error_m).Add("path_length_m", d.path_length_m);
    r.Add("end_rotation_deg", d.end_rotation_deg);
    if (seg.segments > 0) r.Add("t_rel_pct", seg.t_rel_pct).Add("r_rel_deg_per_m", seg.r_rel_deg_per_m);
    caption += fmt::format(": end-point drift {:.2f} % of {:.1f} m, {:.1f} ms CPU per frame (median)", d.drift_pct,
                           d.path_length_m, Percentile(cpu_ms, 50));
  } else {
    std::printf("  no poses.txt: drift not evaluated\n");
  }
  if (!o.out.empty()) {
    WriteKittiTrajectory(o.out, est);
    const std::string tum = TumPathFor(o.out);
    std::vector<double> ts;
    for (auto u : in.utime) ts.push_back(u * 1e-6);
    WriteTumTrajectory(tum, ts, est);
    std::printf("  trajectory: %s (KITTI), %s (TUM)\n", o.out.c_str(), tum.c_str());
  }
  if (!o.plot.empty()) {
    PlotTrajectories(o.plot, est, in.gt, caption);
    std::printf("  plot: %s\n", o.plot.c_str());
  }
  if (!o.anchor_viso2.empty()) CompareWithViso2(o.anchor_viso2, in, est, Percentile(times_ms, 50), &r);
  PrintResult(r);
  return 0;
}

std::string TumPathFor(const std::string& kitti_path) {
  const auto dot = kitti_path.rfind('.');
  const auto slash = kitti_path.rfind('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return kitti_path + ".tum.txt";
  return kitti_path.substr(0, dot) + ".tum" + kitti_path.substr(dot);
}


}  // namespace maploc::vo
