// The data `maploc bench load` replays: real KITTI frames upscaled to the rig's sizes, and the
// place database built from them by the documented mapping-drive sequence
// (modules/placerec/README.md, "A place database from a mapping drive").
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "bench_load.hpp"
#include "camera_messages.hpp"
#include "maploc/camera/rig.hpp"
#include "maploc/camera/rig_standin.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/kitti.hpp"
#include "maploc/pano_frame_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/subprocess.hpp"
#include "maploc/stereo_frame_t.hpp"

namespace maploc::tools::load {

namespace fs = std::filesystem;

namespace {

/// Frames 0..n-1 then n-1..0: a loop of the replay is a continuous drive (forward, a stop of one
/// frame at each end, backward), so VO never sees the jump from the last frame to the first.
std::vector<int> LoopOrder(int n) {
  std::vector<int> order;
  for (int i = 0; i < n; ++i) order.push_back(i);
  for (int i = n - 1; i >= 0; --i) order.push_back(i);
  return order;
}

template <class T>
void WriteMsg(runtime::LogWriter& w, const std::string& channel, const T& m, std::vector<uint8_t>* buf) {
  buf->resize(static_cast<size_t>(m.getEncodedSize()));
  m.encode(buf->data(), 0, static_cast<int>(buf->size()));
  w.Write(m.utime, channel, buf->data(), buf->size());
}

/// Runs `maploc <args>` (this executable) and throws with its last line when it fails.
std::string RunMaploc(const std::vector<std::string>& args) {
  std::vector<std::string> argv{fs::read_symlink("/proc/self/exe").string()};
  argv.insert(argv.end(), args.begin(), args.end());
  const runtime::ProcessResult r = runtime::RunCaptured(argv, 600);
  std::string cmd = "maploc";
  for (const auto& a : args) cmd += " " + a;
  if (r.exit_code != 0)
    throw Error(fmt::format("bench load: `{}` failed (exit {}): {}", cmd, r.exit_code,
                            runtime::LastLine(r.err.empty() ? r.out : r.err)));
  return cmd;
}

cv::Mat Upscaled(const std::string& path, const camera::ImageSize& size, std::vector<uint8_t>* pixels) {
  std::string why;
  if (!camera::LoadGray(path, size, pixels, &why)) throw Error(why);
  const cv::Mat src(size.height, size.width, CV_8UC1, pixels->data());
  cv::Mat dst;
  cv::resize(src, dst, cv::Size(kStereoWidth, kStereoHeight), 0, 0, cv::INTER_LINEAR);
  return dst;
}

void FillFromMat(int64_t utime, const cv::Mat& m, image_t* img) {
  img->utime = utime;
  img->width = m.cols;
  img->height = m.rows;
  img->stride = m.cols;
  img->pixel_format = image_t::FORMAT_GRAY8;
  img->size = m.cols * m.rows;
  img->data.assign(m.data, m.data + img->size);
}

/// The stereo pair at 1280 x 1024 (bilinear, each axis scaled on its own: KITTI's 1226 x 370 is
/// wider than 5:4) and the calib.txt that goes with it (pixel centres scaled as cv::resize does).
void WriteStereo(const kitti::Sequence& seq, int n, const std::string& log_path, const std::string& calib_path) {
  const camera::ImageSize size = camera::CheckSequenceImages(seq);
  const double sx = double(kStereoWidth) / size.width, sy = double(kStereoHeight) / size.height;
  const kitti::StereoCalibration& c = seq.calib;
  const double fx = c.fx * sx, fy = c.fy * sy, cx = (c.cx + 0.5) * sx - 0.5, cy = (c.cy + 0.5) * sy - 0.5;
  std::FILE* f = std::fopen(calib_path.c_str(), "w");
  if (f == nullptr) throw Error(calib_path + ": cannot write");
  for (int cam = 0; cam < 2; ++cam)
    std::fprintf(f, "P%d: %.12e 0 %.12e %.12e 0 %.12e %.12e 0 0 0 1 0\n", cam, fx, cx, cam == 0 ? 0.0 : -fx * c.baseline_m,
                 fy, cy);
  std::fclose(f);
  runtime::LogWriter w(log_path);
  stereo_frame_t m;
  std::vector<uint8_t> pixels, buf;
  const std::vector<int> order = LoopOrder(n);
  for (size_t k = 0; k < order.size(); ++k) {
    const int i = order[k];
    const int64_t utime = camera::kKittiStartUtime + static_cast<int64_t>(k) * 100000;
    FillFromMat(utime, Upscaled(seq.left_images[i], size, &pixels), &m.left);
    FillFromMat(utime, Upscaled(seq.right_images[i], size, &pixels), &m.right);
    m.utime = utime;
    m.seq = static_cast<int32_t>(k);
    m.frame_index = i;
    WriteMsg(w, "CAMERA_STEREO", m, &buf);
  }
  w.Flush();
}

/// Every kPanoEvery-th frame of the loop order, so the 2 Hz head and the 10 Hz pair stay at the
/// same place of the drive loop after loop.
void WritePano(const camera::Rig& rig, int n, const std::string& log_path) {
  const auto masks = camera::LoadRigMasks(rig);
  runtime::LogWriter w(log_path);
  pano_frame_t m;
  m.num_cameras = static_cast<int8_t>(rig.cameras.size());
  m.cameras.resize(rig.cameras.size());
  std::vector<uint8_t> pixels, buf;
  std::string why;
  const std::vector<int> order = LoopOrder(n);
  int written = 0;
  for (size_t k = 0; k < order.size(); k += kPanoEvery) {
    const size_t i = static_cast<size_t>(order[k]);
    const int64_t utime = camera::kKittiStartUtime + static_cast<int64_t>(k) * 100000;
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      if (!camera::LoadGray(rig.images[c][i], rig.cameras[c].size, &pixels, &why)) throw Error(why);
      camera::ApplyMask(masks[c], &pixels);
      camera::FillGrayImage(utime, rig.cameras[c].size, pixels, &m.cameras[c]);
    }
    m.utime = utime;
    m.seq = written++;
    m.frame_index = static_cast<int32_t>(i);
    WriteMsg(w, "CAMERA_PANO", m, &buf);
  }
  w.Flush();
}

}  // namespace

PreparedData PrepareLoadData(const DataOptions& o) {
  if (!fs::exists(fs::path(o.kitti_dir) / "gps.csv"))
    throw Error(o.kitti_dir + "/gps.csv: not found; bench load needs the drive's GNSS fixes (the place database's "
                "positions in the map frame), e.g. --kitti data/kitti_06");
  if (!fs::exists(o.osm)) throw Error(o.osm + ": OSM extract not found (--osm)");
  fs::create_directories(o.work_dir);
  PreparedData d;
  const kitti::Sequence seq = kitti::OpenSequence(o.kitti_dir);
  d.source_frames = static_cast<int>(seq.size()) / kPanoEvery * kPanoEvery;
  if (d.source_frames < kPanoEvery) throw Error(o.kitti_dir + ": fewer than " + std::to_string(kPanoEvery) + " frames");
  d.loop_frames = 2 * d.source_frames;
  const std::string dir = o.work_dir;
  d.stereo_log = dir + "/stereo_1280x1024.lcm";
  d.pano_log = dir + "/pano_6x1024x768.lcm";
  d.calib = dir + "/calib_1280x1024.txt";
  d.database = dir + "/load.pdb";
  // A folder prepared before from the same inputs is reused (the stamp is written last).
  const std::string stamp_path = dir + "/prepared.txt";
  const std::string stamp = fmt::format("kitti {}\nosm {}\nframes {}\n", fs::absolute(o.kitti_dir).string(),
                                        fs::absolute(o.osm).string(), d.source_frames);
  {
    std::ifstream f(stamp_path);
    const std::string have((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (have == stamp) {
      d.steps.push_back("reused the data prepared in " + dir + " (" + stamp_path + " matches)");
      return d;
    }
  }
  auto t = std::chrono::steady_clock::now();
  const auto lap = [&t] {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - t).count();
    t = now;
    return fmt::format(" ({:.1f} s)", s);
  };
  // 1. The six-camera head at the Ladybug2's size, cut from the same KITTI frames.
  camera::StandInOptions so;
  so.kitti_dir = o.kitti_dir;
  so.out_dir = dir + "/rig";
  so.num_cameras = kPanoCameras;
  so.size = {kPanoWidth, kPanoHeight};
  so.max_frames = d.source_frames;
  so.png_compression = 1;  // 240 images of 1024 x 768 in a temporary folder: level 9 takes minutes
  camera::WriteKittiStandInRig(so);
  d.steps.push_back(fmt::format("rig standin --kitti {} --width {} --height {} --max-frames {} --out {}", o.kitti_dir,
                                kPanoWidth, kPanoHeight, d.source_frames, so.out_dir) + lap());
  // 2. The mapping drive and its place database, as modules/placerec/README.md documents it.
  const std::string drive = dir + "/mapping_drive.lcm";
  d.steps.push_back(RunMaploc({"rig2lcm", "--rig", so.out_dir, "--out", drive}) + lap());
  d.steps.push_back(RunMaploc({"placedb", "build", "--log", drive, "--cameras", std::to_string(kPanoCameras),
                               "--positions", "gnss", "--osm", o.osm, "--spacing", "2", "--out", d.database}) + lap());
  d.steps.push_back(RunMaploc({"placedb", "fit", "--db", d.database, "--log", drive, "--positions", "gnss", "--osm",
                               o.osm, "--same-radius", "3", "--different-radius", "10"}) + lap());
  fs::remove(drive);
  // 3. The replay logs (raw frames: a driver hands over raw images, and the camera modules' steps
  //    stay I/O from the page cache instead of PNG decoding).
  WriteStereo(seq, d.source_frames, d.stereo_log, d.calib);
  const camera::ImageSize source = camera::CheckSequenceImages(seq);
  d.steps.push_back(fmt::format("stereo {} frames upscaled {}x{} -> {}x{} (bilinear) in loop order -> {}",
                                d.loop_frames, source.width, source.height, kStereoWidth, kStereoHeight, d.stereo_log) + lap());
  WritePano(camera::OpenRig(so.out_dir), d.source_frames, d.pano_log);
  d.steps.push_back(fmt::format("panorama {} frames (every {}th of the loop) -> {}", d.loop_frames / kPanoEvery,
                                kPanoEvery, d.pano_log) + lap());
  std::ofstream(stamp_path) << stamp;
  return d;
}

}  // namespace maploc::tools::load
