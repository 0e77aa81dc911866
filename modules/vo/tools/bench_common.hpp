#pragma once
// Loading shared by the stereo and monocular benchmarks (images preloaded: timing excludes I/O).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "maploc/common/kitti.hpp"
#include "maploc/vo/camera_model.hpp"
#include "maploc/eval/plot.hpp"
#include "maploc/eval/trajectory.hpp"
#include "maploc/eval/trajectory_io.hpp"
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

}  // namespace maploc::vo
