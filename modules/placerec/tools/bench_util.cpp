#include "bench_util.hpp"

#include <algorithm>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "maploc/common/data_dir.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/build_paths.hpp"

namespace fs = std::filesystem;

namespace maploc::placerec {

std::string ResolveDataDir(const std::string& explicit_dir, const std::string& name) {
  return FindDataDir(MAPLOC_SOURCE_DIR, name, explicit_dir);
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
