#pragma once
// The camera module's parameters and registration (the node itself is in camera_node.cpp).
#include <cstdint>
#include <string>

#include "maploc/common/params.hpp"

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

  template <typename A>
  void Serialize(A* a) {
    a->Visit("kitti", &kitti_dir, "-", "KITTI odometry folder (image_0/1, calib.txt, times.txt[, poses.txt])");
    a->Visit("log", &log, "-", "or an LCM log holding `channel` frames");
    a->Visit("channel", &channel, "-", "output channel (and the channel read from `log`)");
    a->Visit("ground_truth_channel", &ground_truth_channel, "-", "ground truth output; empty = not published");
    a->Visit("stamp", &stamp, "-", "utime: clock (publish time) or source (dataset / log times)");
    a->Visit("loop", &loop, "-", "start over at the end instead of stopping");
    a->Visit("max_frames", &max_frames, "-", "frames replayed; 0 = all", params::NonNegative());
  }
};

/// Registers module type "camera".
void RegisterCameraModule();

}  // namespace maploc::camera
