#pragma once
// The LIBVISO2 anchor of `maploc bench vo --anchor-viso2 BIN`: runs the runner built out of tree by
// ../shared/anchors/libviso2/build.sh on the bench's folder and frames, as a separate process.
// LIBVISO2 is GPL: the project never compiles, links or copies it, it only executes the binary the
// user names.
#include <string>

#include "maploc/eval/trajectory.hpp"
#include "maploc/vo/camera_model.hpp"

namespace maploc {
class JsonObject;
}

namespace maploc::vo {

struct BenchInput;
struct BenchOptions;

struct Viso2Result {
  double median_ms = 0.0;         // the runner's per-frame process() median, frames 1..N-1 [ms]
  double printed_drift_pct = 0.0; // the runner's own end-point drift print [%]
  eval::Trajectory poses;         // its KITTI-format output, T_cam0_cam per frame
};

/// Throws maploc::Error naming `bin` when it is not an executable file (checked before the bench's
/// own run so a typo fails at once).
void CheckViso2Binary(const std::string& bin);

/// Runs `bin DIR f cu cv baseline_m N OUT` with stdout/stderr captured to temporary files and a
/// time limit; throws maploc::Error naming `bin` and what failed (could not start, killed after
/// the time limit, non-zero exit, no `median_ms X drift_pct Y` line, wrong number of poses).
Viso2Result RunViso2(const std::string& bin, const std::string& kitti_dir, const CameraModel& camera, size_t frames);

/// Preconditions of `--anchor-viso2` (stereo, native frames, a poses.txt, an executable binary),
/// checked before the bench's own run; throws maploc::Error.
void CheckViso2Anchor(const BenchOptions& o, const BenchInput& in);

/// Runs the anchor on the bench's frames, prints the ours-vs-LIBVISO2 table and adds
/// viso2_median_ms, viso2_drift_pct, time_ratio_vs_viso2 and drift_ratio_vs_viso2 to *result.
/// Both drifts come from the project's evaluator (the runner's output poses, not its print).
void CompareWithViso2(const std::string& bin, const BenchInput& in, const eval::Trajectory& est, double ours_median_ms,
                      JsonObject* result);

}  // namespace maploc::vo
