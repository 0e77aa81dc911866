#pragma once
// The `vo` node: CAMERA_STEREO (stereo_frame_t) -> VO_DELTA (vo_delta_t). A thin adapter around
// StereoOdometry; on failure it publishes the status (lost, with the odometry unchanged) and
// keeps going, so the pipeline never blocks on VO.
#include <memory>
#include <string>

#include "maploc/runtime/module.hpp"
#include "maploc/stereo_frame_t.hpp"
#include "maploc/vo/planar.hpp"
#include "maploc/vo/stereo_odometry.hpp"
#include "maploc/vo_delta_t.hpp"

namespace maploc::vo {

struct VoNodeParams {
  std::string input = "CAMERA_STEREO";  // stereo_frame_t channel
  std::string output = "VO_DELTA";      // vo_delta_t channel
  std::string calib;                    // KITTI calib.txt (P0/P1), or
  std::string camera_yaml;              // YAML camera model (camera_file.hpp)
  StereoParams stereo;                  // `stereo:` sub-map

  template <typename A>
  void Serialize(A* a) {
    a->Visit("input", &input, "-", "stereo_frame_t channel");
    a->Visit("output", &output, "-", "vo_delta_t channel");
    a->Visit("calib", &calib, "-", "KITTI calib.txt (P0/P1); exactly one of calib and camera_yaml");
    a->Visit("camera_yaml", &camera_yaml, "-", "YAML camera model (fx, fy, cx, cy, baseline_m[, width, height])");
    a->VisitStruct("stereo", &stereo, "stereo odometry");
  }
};

class VoNode : public runtime::Module {
 public:
  void Configure(const runtime::ConfigNode& cfg) override;
  void Connect(runtime::Ports& ports) override;
  runtime::StepStatus Step(const runtime::StepContext& ctx) noexcept override;

 private:
  VoNodeParams p_;
  std::unique_ptr<StereoOdometry> vo_;
  PlanarIntegrator odom_;
  runtime::Input<stereo_frame_t>* frames_ = nullptr;
  runtime::Output<vo_delta_t>* out_ = nullptr;
  int64_t* lost_ = nullptr;
  int64_t* degraded_ = nullptr;
  int64_t* bad_image_ = nullptr;
  runtime::RtLog* log_ = nullptr;
  int64_t last_utime_ = 0;
};

void RegisterVoNode();

}  // namespace maploc::vo
