#include "viso2_anchor.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include <fmt/format.h>

#include "bench_common.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/kitti.hpp"
#include "maploc/common/result.hpp"
#include "maploc/runtime/subprocess.hpp"

namespace maploc::vo {
namespace {

namespace fs = std::filesystem;

// LIBVISO2 takes ~25 ms per KITTI frame plus the PNG reads: a minute plus a second per frame only
// stops a runner that hangs.
double TimeLimitS(size_t frames) { return 60.0 + static_cast<double>(frames); }

/// A temporary folder removed on every exit path.
struct TempDir {
  fs::path path;
  TempDir() : path(fs::temp_directory_path() / fmt::format("maploc_viso2_{}", ::getpid())) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

}  // namespace

void CheckViso2Binary(const std::string& bin) {
  struct stat st {};
  if (::stat(bin.c_str(), &st) != 0)
    throw Error(fmt::format("--anchor-viso2 {}: no such file (build it with bash ../shared/anchors/libviso2/build.sh "
                            "OUT_DIR and pass OUT_DIR/viso2_runner)", bin));
  if (!S_ISREG(st.st_mode) || ::access(bin.c_str(), X_OK) != 0)
    throw Error(fmt::format("--anchor-viso2 {}: not an executable file", bin));
}

Viso2Result RunViso2(const std::string& bin, const std::string& kitti_dir, const CameraModel& camera, size_t frames) {
  CheckViso2Binary(bin);
  const TempDir tmp;
  const fs::path poses = tmp.path / "poses.txt";
  // A bare file name is the file in the current folder (as CheckViso2Binary found it), not a PATH look-up.
  const std::vector<std::string> args = {bin.find('/') == std::string::npos ? "./" + bin : bin, kitti_dir, fmt::format("{:.17g}", camera.fx),
                                         fmt::format("{:.17g}", camera.cx), fmt::format("{:.17g}", camera.cy),
                                         fmt::format("{:.17g}", camera.baseline_m), std::to_string(frames),
                                         poses.string()};
  const runtime::ProcessResult run = runtime::RunCaptured(args, TimeLimitS(frames));
  const std::string err_line = runtime::LastLine(run.err);
  const std::string said = err_line.empty() ? "" : fmt::format(" (stderr: {})", err_line);
  if (run.signal != 0) throw Error(fmt::format("--anchor-viso2 {}: killed by signal {}{}", bin, run.signal, said));
  if (run.exit_code != 0)
    throw Error(fmt::format("--anchor-viso2 {}: exited with status {}{}", bin, run.exit_code, said));
  Viso2Result r;
  const std::string& text = run.out;
  const auto at = text.find("median_ms ");
  if (at == std::string::npos ||
      std::sscanf(text.c_str() + at, "median_ms %lf drift_pct %lf", &r.median_ms, &r.printed_drift_pct) != 2)
    throw Error(fmt::format("--anchor-viso2 {}: no 'median_ms X drift_pct Y' line in its output (got '{}')", bin,
                            runtime::LastLine(text)));
  try {
    for (const auto& p : kitti::ReadPoses(poses.string())) r.poses.push_back(eval::FromKittiPose(p));
  } catch (const Error& e) {
    throw Error(fmt::format("--anchor-viso2 {}: its poses: {}", bin, e.what()));
  }
  if (r.poses.size() != frames)
    throw Error(fmt::format("--anchor-viso2 {}: wrote {} poses for {} frames", bin, r.poses.size(), frames));
  const Eigen::Isometry3d first_inv = r.poses.front().inverse();
  for (auto& p : r.poses) p = first_inv * p;
  return r;
}

void CheckViso2Anchor(const BenchOptions& o, const BenchInput& in) {
  if (!o.upscale.empty()) throw Error("--anchor-viso2 runs LIBVISO2 on the native frames: drop --upscale");
  if (in.gt.empty()) throw Error(fmt::format("--anchor-viso2: {} has no poses.txt to measure drift against", o.kitti_dir));
  CheckViso2Binary(o.anchor_viso2);
}

void CompareWithViso2(const std::string& bin, const BenchInput& in, const eval::Trajectory& est, double ours_median_ms,
                      JsonObject* result) {
  const Viso2Result v = RunViso2(bin, in.seq.dir, in.camera, in.left.size());
  const double ours_drift = EvaluateDrift(est, in.gt).drift_pct;
  const double viso2_drift = EvaluateDrift(v.poses, in.gt).drift_pct;
  const double time_ratio = ours_median_ms / v.median_ms, drift_ratio = ours_drift / viso2_drift;
  // Both times are wall clock around one frame's processing, pyramid building included, frame 0 left out.
  std::printf("  LIBVISO2 anchor: %s on the same %zu frames, run after ours\n", bin.c_str(), in.left.size());
  std::printf("    %-20s %9s %9s %14s\n", "", "ours", "LIBVISO2", "ours/LIBVISO2");
  std::printf("    %-20s %9.2f %9.2f %14.3f\n", "median wall ms/frame", ours_median_ms, v.median_ms, time_ratio);
  std::printf("    %-20s %9.3f %9.3f %14.3f\n", "end-point drift %", ours_drift, viso2_drift, drift_ratio);
  std::printf("    (LIBVISO2's drift from its poses by our evaluator; its own print: %.3f %%)\n", v.printed_drift_pct);
  result->Add("viso2_median_ms", v.median_ms).Add("viso2_drift_pct", viso2_drift);
  result->Add("time_ratio_vs_viso2", time_ratio).Add("drift_ratio_vs_viso2", drift_ratio);
}

}  // namespace maploc::vo
