#pragma once
// Stereo frames from a KITTI odometry folder (algorithm-core side of the camera module: no LCM,
// no threads). Image sizes are checked up front from the PNG headers, so a folder with a frame of
// the wrong size is rejected at start-up with the file named, not half-way through a run.
#include <cstdint>
#include <string>
#include <vector>

#include "maploc/common/kitti.hpp"

namespace maploc::camera {

struct ImageSize {
  int width = 0;   // [px]
  int height = 0;  // [px]
  bool operator==(const ImageSize& o) const { return width == o.width && height == o.height; }
};

/// Width and height from a PNG's IHDR chunk (no decoding); throws maploc::Error naming the file.
ImageSize PngSize(const std::string& path);

/// Every left and right image must have the size of image_0/000000.png; returns that size.
/// Throws maploc::Error naming the first offending file, its size and the expected one.
ImageSize CheckSequenceImages(const kitti::Sequence& seq);

/// Decodes an 8-bit grey PNG into `pixels` (row-major, stride = width); returns false (with a
/// one-line reason in *why) when unreadable or not of `expected` size. Reuses the vector's storage.
bool LoadGray(const std::string& path, const ImageSize& expected, std::vector<uint8_t>* pixels, std::string* why);

/// KITTI frame times start at 0; logs need absolute capture times. Frames are placed at
/// start_utime + t_i (default start: 2011-09-30 12:00 UTC, the day sequence 06 was recorded).
constexpr int64_t kKittiStartUtime = 1317384000000000;

}  // namespace maploc::camera
