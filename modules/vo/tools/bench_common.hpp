#pragma once
// Loading shared by the stereo and monocular benchmarks (images preloaded: timing excludes I/O).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "maploc/common/error.hpp"
#include "maploc/common/kitti.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/vo/camera_model.hpp"
#include "maploc/eval/plot.hpp"
#include "maploc/eval/trajectory.hpp"
#include "maploc/eval/trajectory_io.hpp"
#include "camera_file.hpp"
#include "vo_bench.hpp"

namespace maploc::vo {

using eval::EvaluateDrift;
using eval::FromKittiPose;
using eval::KittiSegmentErrors;
using eval::PathLength;
using eval::PlotTrajectories;
using eval::Trajectory;
using eval::WriteKittiTrajectory;
using eval::WriteTumTrajectory;

struct BenchInput {
  kitti::Sequence seq;
  CameraModel camera;
  std::vector<cv::Mat> left, right;
  std::vector<int64_t> utime;
  Trajectory gt;  // relative to the first frame; empty without poses.txt
  cv::Size size, native;
};

BenchInput LoadBenchInput(const BenchOptions& o, bool need_right);
void PrintTiming(const char* what, std::vector<double> v);
std::string TumPathFor(const std::string& kitti_path);

/// Applies `--set key=value` overrides to *p through the parameter archive (the same keys, types
/// and ranges as the config section); throws maploc::Error on an unknown key or a bad value.
template <typename S>
void ApplySets(const std::vector<std::string>& sets, S* p) {
  std::string yaml;
  for (const auto& kv : sets) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) throw Error("--set '" + kv + "': expected key=value");
    yaml += kv.substr(0, eq) + ": " + kv.substr(eq + 1) + "\n";
  }
  const runtime::ConfigNode node = runtime::ConfigNode::FromString(yaml, "--set");
  runtime::ReadParams(node, p);
  node.CheckAllUsed();
}

}  // namespace maploc::vo
