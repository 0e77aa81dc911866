#pragma once
// `maploc bench load` (bench_load.cpp): the rig's sensors replayed in real time through the whole
// chain. The replayed data is prepared by bench_load_data.cpp.
#include <string>
#include <vector>

namespace maploc::tools::load {

constexpr int kStereoWidth = 1280, kStereoHeight = 1024;  // DESIGN's stereo pair [px]
constexpr int kPanoWidth = 1024, kPanoHeight = 768;       // a Ladybug2 camera [px]
constexpr int kPanoCameras = 6;
constexpr int kPanoEvery = 5;  // 10 Hz stereo : 2 Hz panorama

struct DataOptions {
  std::string kitti_dir;  // KITTI odometry folder with gps.csv (the place database's positions)
  std::string osm;        // the OSM extract mcl runs on (the database's map frame)
  std::string work_dir;   // created; everything below is written here
};

struct PreparedData {
  int source_frames = 0;   // KITTI frames used (a multiple of kPanoEvery)
  int loop_frames = 0;     // stereo frames per loop: forward then backward, 2 x source_frames
  std::string stereo_log;  // CAMERA_STEREO, kStereoWidth x kStereoHeight raw GRAY8, loop order
  std::string pano_log;    // CAMERA_PANO, kPanoCameras x kPanoWidth x kPanoHeight raw GRAY8, every kPanoEvery-th
  std::string calib;       // calib.txt of the upscaled pair
  std::string database;    // place database from the mapping drive (placedb build --log, fit)
  std::vector<std::string> steps;  // what was done, one line each (printed)
};

/// Cuts the six-camera stand-in from the KITTI frames, records the mapping drive (maploc rig2lcm),
/// builds and fits the place database from it (maploc placedb build --log / fit, child processes
/// of this executable), and writes the replay logs: the stereo pair upscaled to 1280 x 1024, and
/// the panoramas, both in loop order (frames 0..n-1 then n-1..0, so looping is a continuous drive
/// that reverses at each end). Throws maploc::Error naming the file or the failed command.
PreparedData PrepareLoadData(const DataOptions& options);

}  // namespace maploc::tools::load
