#pragma once
// An N-camera rig folder (a panoramic head such as a Ladybug2: one image folder per camera), the
// algorithm-core side of the camera module's panoramic source: no LCM, no threads.
//
// Layout of a rig folder (every reader throws maploc::Error naming the file, line and field):
//   rig.txt        one line per camera: `name width height fx fy cx cy r11 r12 r13 t1 r21 r22 r23
//                  t2 r31 r32 r33 t3` (pinhole [px], T_rig_cam row-major [m]); `#` starts a comment
//   <name>/        the camera's frames, PNG, sorted by name (frame = index); all folders alike
//   times.txt      capture time of each frame [s] from the start of the drive (KITTI format)
//   poses.txt      optional: pose of the rig frame per frame (KITTI 3 x 4 row-major) = GROUND_TRUTH
//   gps.csv        optional: `frame,raw_frame,lat_deg,lon_deg,alt_m` per frame = GNSS
//   masks/<name>.png  optional: per-camera mask of the camera's size, non-zero = usable pixel
//
// Masks are applied by the source: masked pixels are published as 0. Every consumer (placerec,
// `placedb build --log` of a recording, a viewer) then sees the same pixels without knowing the
// masks, and a database built from a recording of the rig has the same zeros as the queries, so
// fully masked DIRD cells are identical in both and add nothing to the L1 distance.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "maploc/camera/stereo_source.hpp"
#include "maploc/common/kitti.hpp"

namespace maploc::camera {

struct RigCamera {
  std::string name;                      // folder name (cam0 ...)
  ImageSize size;                        // [px]
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pinhole intrinsics [px]
  std::array<double, 12> T_rig_cam{};     // camera pose in the rig frame, 3 x 4 row-major [m]
  std::string mask_path;                 // masks/<name>.png, "" = no mask
};

struct Rig {
  std::string dir;
  std::vector<RigCamera> cameras;
  std::vector<double> times_s;                 // [s] from the drive's start
  std::vector<kitti::Pose34> poses;            // empty when the folder has no poses.txt
  std::vector<kitti::GpsRow> gps;              // empty when the folder has no gps.csv
  std::vector<std::vector<std::string>> images;  // [camera][frame]
  size_t size() const { return times_s.size(); }
};

/// Reads rig.txt, times.txt, the camera folders and the optional files. Checks that every camera
/// folder has one image per line of times.txt, poses.txt and gps.csv (when present) cover every
/// frame, and every image and mask has its camera's size (from the PNG headers).
Rig OpenRig(const std::string& dir);

/// Writes rig.txt for these cameras (the inverse of OpenRig's reader).
void WriteRigCalibration(const std::string& path, const std::vector<RigCamera>& cameras);

/// Masks of the rig's cameras, GRAY8 of each camera's size (empty vector = no mask).
std::vector<std::vector<uint8_t>> LoadRigMasks(const Rig& rig);

/// Sets pixels whose mask value is 0 to 0; an empty mask leaves the image unchanged.
void ApplyMask(const std::vector<uint8_t>& mask, std::vector<uint8_t>* pixels);

}  // namespace maploc::camera
