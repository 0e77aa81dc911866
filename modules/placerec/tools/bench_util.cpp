#include "bench_util.hpp"

#include <algorithm>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "maploc/common/error.hpp"
#include "maploc/common/build_paths.hpp"

namespace fs = std::filesystem;

namespace maploc::placerec {

std::string ResolveDataDir(const std::string& explicit_dir, const std::string& name) {
  if (!explicit_dir.empty()) {
    if (!fs::is_directory(explicit_dir)) throw Error("data folder " + explicit_dir + " does not exist");
    return explicit_dir;
  }
  const std::string root = MAPLOC_SOURCE_DIR;
  const std::vector<std::string> tried = {root + "/../shared/data/" + name, root + "/../../shared/data/" + name};
  for (const auto& t : tried)
    if (fs::is_directory(t)) return fs::weakly_canonical(t).string();
  throw Error("data set '" + name + "' not found (tried " + tried[0] + " and " + tried[1] +
              "); pass the paths on the command line");
}

std::vector<std::string> ListImages(const std::string& dir) {
  if (!fs::is_directory(dir)) throw Error("image folder " + dir + " does not exist");
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".pgm" || ext == ".ppm" || ext == ".bmp")
      files.push_back(e.path().string());
  }
  if (files.empty()) throw Error("image folder " + dir + " holds no .jpg/.png/.pgm/.ppm/.bmp files");
  std::sort(files.begin(), files.end());
  return files;
}

cv::Mat ReadImage(const std::string& path, bool grey) {
  cv::Mat m = cv::imread(path, grey ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
  if (m.empty()) throw Error("image " + path + ": cannot be read or decoded");
  return m;
}

}  // namespace maploc::placerec
