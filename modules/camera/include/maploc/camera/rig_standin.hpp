#pragma once
// A six-camera stand-in for a panoramic head, cut from real KITTI frames (no public Ladybug2
// recording is available here). Camera c of frame i is a 4:3 crop of KITTI frame i of one eye
// (left = cam0, right = cam1), the crops evenly spaced across the image width and resampled to
// the requested size. Each crop is an exact pinhole camera: same orientation and centre as the
// eye, principal point shifted by the crop offset and scaled by the resampling, so rig.txt holds
// true intrinsics. It is NOT a 360-degree head: the six fields of view overlap (about 38 deg each,
// together the eye's 82 deg), all facing forward.
#include <string>
#include <vector>

#include "maploc/camera/rig.hpp"
#include "maploc/camera/stereo_source.hpp"

namespace maploc::camera {

struct CropRect {
  int x0 = 0, y0 = 0, width = 0, height = 0;  // [px] in the source image
};

/// num_cameras crops of aspect out.width / out.height, as tall as the source allows, evenly spaced
/// from the left edge to the right edge. Throws maploc::Error when they do not fit.
std::vector<CropRect> StandInCrops(const ImageSize& source, const ImageSize& out, int num_cameras);

struct StandInOptions {
  std::string kitti_dir;         // KITTI odometry folder (image_0/1, calib.txt, times.txt[, poses.txt, gps.csv])
  std::string out_dir;           // rig folder to write (created; existing camera folders replaced)
  bool right_eye = false;        // cut from image_1 (0.54 m to the right) instead of image_0
  int num_cameras = 6;           // [-]
  ImageSize size{160, 120};      // per-camera image size [px]
  int max_frames = 0;            // 0 = all frames
  std::string gps_csv;           // per-frame GNSS CSV; "" = kitti_dir/gps.csv when it exists
  int png_compression = 9;       // PNG level 0-9: 9 for folders that are kept, 1 for large temporary ones [-]
};

/// Writes the rig folder (rig.txt, cam0..camN-1/, times.txt, poses.txt of the eye, gps.csv);
/// returns the number of frames written. Throws maploc::Error naming the file on bad input.
size_t WriteKittiStandInRig(const StandInOptions& options);

}  // namespace maploc::camera
