#include "maploc/camera/rig_standin.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "maploc/common/error.hpp"

namespace fs = std::filesystem;

namespace maploc::camera {

std::vector<CropRect> StandInCrops(const ImageSize& source, const ImageSize& out, int num_cameras) {
  if (num_cameras < 1 || num_cameras > 127) throw Error("stand-in: cameras must be 1..127, got " + std::to_string(num_cameras));
  if (out.width < 1 || out.height < 1) throw Error("stand-in: the output size must be positive");
  const double aspect = static_cast<double>(out.width) / out.height;
  int w = static_cast<int>(std::lround(source.height * aspect));
  int h = source.height;
  if (w > source.width) {
    w = source.width;
    h = static_cast<int>(std::lround(w / aspect));
  }
  if (w < 1 || h < 1) throw Error("stand-in: the source image is too small for the crops");
  std::vector<CropRect> crops;
  for (int c = 0; c < num_cameras; ++c) {
    const int x0 = num_cameras == 1 ? (source.width - w) / 2
                                    : static_cast<int>(std::lround(c * double(source.width - w) / (num_cameras - 1)));
    crops.push_back(CropRect{x0, (source.height - h) / 2, w, h});
  }
  return crops;
}

namespace {

// Pinhole model of a crop resampled to `out` (pixel centres at integer coordinates: a source
// pixel u maps to (u - x0 + 0.5) * s - 0.5).
RigCamera CropCamera(const kitti::StereoCalibration& k, const CropRect& r, const ImageSize& out, int c) {
  RigCamera cam;
  cam.name = "cam" + std::to_string(c);
  cam.size = out;
  const double sx = static_cast<double>(out.width) / r.width, sy = static_cast<double>(out.height) / r.height;
  cam.fx = k.fx * sx;
  cam.fy = k.fy * sy;
  cam.cx = (k.cx - r.x0 + 0.5) * sx - 0.5;
  cam.cy = (k.cy - r.y0 + 0.5) * sy - 0.5;
  cam.T_rig_cam = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};  // every crop shares the eye's pose
  return cam;
}

void WriteLines(const std::string& path, const std::vector<std::string>& lines) {
  std::ofstream out(path);
  if (!out) throw Error(path + ": cannot write");
  for (const auto& l : lines) out << l << '\n';
  if (!out) throw Error(path + ": write failed");
}

}  // namespace

size_t WriteKittiStandInRig(const StandInOptions& o) {
  const kitti::Sequence seq = kitti::OpenSequence(o.kitti_dir);
  const ImageSize src = CheckSequenceImages(seq);
  const auto crops = StandInCrops(src, o.size, o.num_cameras);
  const size_t n = o.max_frames > 0 ? std::min(seq.size(), static_cast<size_t>(o.max_frames)) : seq.size();
  fs::create_directories(o.out_dir);
  std::vector<RigCamera> cams;
  for (int c = 0; c < o.num_cameras; ++c) {
    cams.push_back(CropCamera(seq.calib, crops[static_cast<size_t>(c)], o.size, c));
    fs::remove_all(fs::path(o.out_dir) / cams.back().name);
    fs::create_directories(fs::path(o.out_dir) / cams.back().name);
  }
  WriteRigCalibration(o.out_dir + "/rig.txt", cams);
  const auto& files = o.right_eye ? seq.right_images : seq.left_images;
  if (o.png_compression < 0 || o.png_compression > 9)
    throw Error("rig standin: PNG compression must be 0-9, got " + std::to_string(o.png_compression));
  const std::vector<int> png = {cv::IMWRITE_PNG_COMPRESSION, o.png_compression};
  for (size_t i = 0; i < n; ++i) {
    const cv::Mat img = cv::imread(files[i], cv::IMREAD_GRAYSCALE);
    if (img.empty()) throw Error(files[i] + ": cannot decode image");
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu.png", i);
    for (int c = 0; c < o.num_cameras; ++c) {
      const CropRect& r = crops[static_cast<size_t>(c)];
      cv::Mat view;
      const bool shrink = o.size.width < r.width;
      cv::resize(img(cv::Rect(r.x0, r.y0, r.width, r.height)), view, cv::Size(o.size.width, o.size.height), 0, 0,
                 shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
      const std::string path = o.out_dir + "/" + cams[static_cast<size_t>(c)].name + "/" + name;
      if (!cv::imwrite(path, view, png)) throw Error(path + ": cannot write");
    }
  }
  char buf[256];
  std::vector<std::string> times, poses;
  for (size_t i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof(buf), "%.6e", seq.times_s[i]);
    times.push_back(buf);
  }
  WriteLines(o.out_dir + "/times.txt", times);
  if (!seq.poses.empty()) {
    // The right eye sits at x = +baseline in the left camera's frame (P1(0,3) = -fx * baseline).
    const double b = o.right_eye ? seq.calib.baseline_m : 0.0;
    for (size_t i = 0; i < n; ++i) {
      kitti::Pose34 T = seq.poses[i];
      T.col(3) += b * T.col(0);
      std::string line;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) {
          std::snprintf(buf, sizeof(buf), "%s%.9e", line.empty() ? "" : " ", T(r, c));
          line += buf;
        }
      poses.push_back(line);
    }
    WriteLines(o.out_dir + "/poses.txt", poses);
  } else {
    fs::remove(o.out_dir + "/poses.txt");
  }
  const std::string gps = !o.gps_csv.empty() ? o.gps_csv
                          : fs::exists(o.kitti_dir + "/gps.csv") ? o.kitti_dir + "/gps.csv" : std::string();
  if (!gps.empty()) {
    // The vehicle's GNSS antenna does not move with the eye: the same fixes for both eyes.
    std::vector<std::string> rows = {"frame,raw_frame,lat_deg,lon_deg,alt_m"};
    for (const auto& g : kitti::ReadGpsCsv(gps)) {
      if (g.frame < 0 || static_cast<size_t>(g.frame) >= n) continue;
      std::snprintf(buf, sizeof(buf), "%d,%d,%.14f,%.14f,%.6f", g.frame, g.frame, g.lat_deg, g.lon_deg, g.alt_m);
      rows.push_back(buf);
    }
    WriteLines(o.out_dir + "/gps.csv", rows);
  }
  return n;
}

}  // namespace maploc::camera
