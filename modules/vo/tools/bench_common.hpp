#pragma once
// Loading shared by the stereo and monocular benchmarks (images preloaded: timing excludes I/O).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "maploc/common/kitti.hpp"
#include "maploc/vo/camera_model.hpp"
#include "maploc/eval/trajectory.hpp"
#include "vo_bench.hpp"

namespace maploc::vo {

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
/// CPU time of the calling thread [ms]: unaffected by other processes on a shared core.
double ThreadCpuMs();
std::string TumPathFor(const std::string& kitti_path);

}  // namespace maploc::vo
