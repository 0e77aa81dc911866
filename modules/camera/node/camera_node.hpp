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

// The panoramic source (pano_node.cpp): an N-camera rig folder (maploc/camera/rig.hpp) or a log
// of its frames -> CAMERA_PANO (+ GROUND_TRUTH, GNSS when the rig has them). A setup with a
// panoramic head and a stereo pair runs one `camera` and one `pano_camera` instance.
struct PanoCameraParams {
  std::string rig_dir;                                // rig folder (rig.txt, cam*/, times.txt[, poses.txt, gps.csv, masks/])
  std::string log;                                    // or an LCM log holding `channel` frames (maploc rig2lcm)
  std::string channel = "CAMERA_PANO";                // output channel (and the channel read from `log`)
  std::string ground_truth_channel = "GROUND_TRUTH";  // "" = not published
  std::string gnss_channel = "GNSS";                  // "" = not published
  std::string stamp = "clock";                        // utime: clock (now) | source (rig / log times)
  bool loop = false;                                  // start over at the end instead of stopping
  int64_t frame_step = 1;                             // publish every n-th frame of the source [-]
  int64_t max_frames = 0;                             // frames published; 0 = all [-]
  // The rate is the runtime's `rate_hz` key (default 2 Hz: DESIGN's 1-2 Hz panorama).
  bool Validate(std::string* why) const;

  template <typename A>
  void Serialize(A* a) {
    a->Visit("rig", &rig_dir, "-", "rig folder: rig.txt, cam*/ images, times.txt[, poses.txt, gps.csv, masks/]");
    a->Visit("log", &log, "-", "or an LCM log holding `channel` frames (maploc rig2lcm)");
    a->Visit("channel", &channel, "-", "output channel (and the channel read from `log`)");
    a->Visit("ground_truth_channel", &ground_truth_channel, "-", "ground truth output; empty = not published");
    a->Visit("gnss_channel", &gnss_channel, "-", "GNSS output; empty = not published");
    a->Visit("stamp", &stamp, "-", "utime: clock (publish time) or source (rig / log times)");
    a->Visit("loop", &loop, "-", "start over at the end instead of stopping");
    a->Visit("frame_step", &frame_step, "-",
             "publish every n-th source frame (10 Hz frames at rate_hz 2: 5 keeps the drive's pace)", params::AtLeast(1));
    a->Visit("max_frames", &max_frames, "-", "frames published; 0 = all", params::NonNegative());
  }
};

/// Registers module type "pano_camera".
void RegisterPanoCameraModule();

}  // namespace maploc::camera
