#pragma once
// The camera module's parameters and registration (the node itself is in camera_node.cpp).
#include <cstdint>
#include <string>

namespace maploc::camera {

struct CameraParams {
  std::string kitti_dir;                          // KITTI odometry folder (image_0/1, calib, times[, poses])
  std::string log;                                // or an LCM log holding `channel` frames
  std::string channel = "CAMERA_STEREO";          // output channel (and the channel read from `log`)
  std::string ground_truth_channel = "GROUND_TRUTH";  // "" = do not publish ground truth
  std::string stamp = "clock";                    // utime: clock (now) | source (dataset / log times)
  bool loop = false;                              // start over at the end instead of stopping
  int64_t max_frames = 0;                         // 0 = all frames [-]
  // The rate is the runtime's `rate_hz` key (default 10 Hz).
  bool Validate(std::string* why) const;
};

/// Registers module type "camera".
void RegisterCameraModule();

}  // namespace maploc::camera
