#pragma once
// The bundled KITTI 06 files (data/kitti_06) arranged in the layout of ../shared/data under the
// build tree, for the tests that generate scenarios from them.
#include <unistd.h>

#include <filesystem>
#include <map>
#include <string>

#include "maploc/common/build_paths.hpp"

namespace maploc::mcl::test {

/// The bundled KITTI 07 drive (data/kitti_07_drive: ground truth, RTK GPS, OSM extract, laid out
/// like ../shared/data) and its OSM extract.
inline const std::string kKitti07Drive = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_07_drive";
inline const std::string kKitti07Osm = kKitti07Drive + "/kitti_gps_osm_karlsruhe/osm/kitti_07.osm";

/// Copies the files once into MAPLOC_BINARY_DIR/<folder> and returns that folder. ctest runs the
/// cases of a file in parallel processes: each file is copied, then renamed atomically.
inline std::string BundledDriveDir(const std::string& folder) {
  namespace fs = std::filesystem;
  const fs::path src = fs::path(MAPLOC_SOURCE_DIR) / "data" / "kitti_06";
  const fs::path dst = fs::path(MAPLOC_BINARY_DIR) / folder;
  const std::map<std::string, std::string> files = {
      {"kitti_odometry_ground_truth/poses/06.txt", "poses.txt"},
      {"kitti_odometry_ground_truth/times/06.txt", "times.txt"},
      {"kitti_gps_osm_karlsruhe/gps_per_odometry_frame/06.csv", "gps.csv"},
      {"kitti_gps_osm_karlsruhe/osm/kitti_06.osm", "kitti_06.osm"}};
  for (const auto& [rel, name] : files) {
    const fs::path to = dst / rel;
    fs::create_directories(to.parent_path());
    if (fs::exists(to)) continue;
    const fs::path tmp = to.string() + ".tmp" + std::to_string(::getpid());
    fs::copy_file(src / name, tmp, fs::copy_options::overwrite_existing);
    fs::rename(tmp, to);
  }
  return dst.string();
}

}  // namespace maploc::mcl::test
