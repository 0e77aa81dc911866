#include "maploc/camera/rig.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "maploc/common/error.hpp"

namespace fs = std::filesystem;

namespace maploc::camera {
namespace {

constexpr const char* kRigFields[] = {"name", "width", "height", "fx", "fy", "cx", "cy", "r11", "r12", "r13", "t1",
                                      "r21", "r22", "r23", "t2", "r31", "r32", "r33", "t3"};
constexpr size_t kNumRigFields = sizeof(kRigFields) / sizeof(kRigFields[0]);

double Number(const std::string& tok, const std::string& where, const char* field) {
  try {
    size_t used = 0;
    const double v = std::stod(tok, &used);
    if (used == tok.size() && std::isfinite(v)) return v;
  } catch (...) {
  }
  throw Error(where + ": field '" + field + "' = '" + tok + "' is not a finite number");
}

RigCamera ParseCameraLine(const std::vector<std::string>& tok, const std::string& where) {
  if (tok.size() != kNumRigFields)
    throw Error(where + ": " + std::to_string(tok.size()) + " fields, expected " + std::to_string(kNumRigFields) +
                " (name width height fx fy cx cy and T_rig_cam as 12 numbers)");
  RigCamera c;
  c.name = tok[0];
  if (c.name.find('/') != std::string::npos || c.name == "." || c.name == "..")
    throw Error(where + ": field 'name' = '" + c.name + "' must be a plain folder name");
  double v[kNumRigFields];
  for (size_t i = 1; i < kNumRigFields; ++i) v[i] = Number(tok[i], where, kRigFields[i]);
  for (size_t i = 1; i < 3; ++i)
    if (v[i] < 1 || v[i] != std::floor(v[i]) || v[i] > 65535)
      throw Error(where + ": field '" + kRigFields[i] + "' = '" + tok[i] + "' must be a positive whole number [px]");
  c.size = ImageSize{static_cast<int>(v[1]), static_cast<int>(v[2])};
  if (!(v[3] > 0) || !(v[4] > 0)) throw Error(where + ": fields 'fx' and 'fy' must be > 0 [px]");
  c.fx = v[3], c.fy = v[4], c.cx = v[5], c.cy = v[6];
  for (size_t i = 0; i < 12; ++i) c.T_rig_cam[i] = v[7 + i];
  // The rotation must be one (rows orthonormal to 1e-6): a typo in rig.txt is caught here.
  for (int r = 0; r < 3; ++r)
    for (int s = 0; s < 3; ++s) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) dot += c.T_rig_cam[r * 4 + k] * c.T_rig_cam[s * 4 + k];
      if (std::abs(dot - (r == s ? 1.0 : 0.0)) > 1e-6)
        throw Error(where + ": the rotation r11..r33 of T_rig_cam is not orthonormal (rows " + std::to_string(r + 1) +
                    " and " + std::to_string(s + 1) + ")");
    }
  return c;
}

std::vector<RigCamera> ReadRigCalibration(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the rig calibration (no such file or not readable)");
  std::vector<RigCamera> cams;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ss(line);
    std::vector<std::string> tok;
    for (std::string t; ss >> t;) tok.push_back(t);
    if (tok.empty()) continue;
    const std::string where = path + ":" + std::to_string(n);
    cams.push_back(ParseCameraLine(tok, where));
    for (size_t k = 0; k + 1 < cams.size(); ++k)
      if (cams[k].name == cams.back().name) throw Error(where + ": camera '" + cams.back().name + "' listed twice");
  }
  if (cams.empty()) throw Error(path + ": no camera lines (expected `name width height fx fy cx cy` + T_rig_cam)");
  if (cams.size() > 127) throw Error(path + ": " + std::to_string(cams.size()) + " cameras, at most 127 fit pano_frame_t");
  return cams;
}

std::vector<std::string> ListPngs(const std::string& dir) {
  if (!fs::is_directory(dir)) throw Error(dir + ": camera folder not found (rig.txt names it)");
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".png") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

void CheckSize(const std::string& path, const RigCamera& c, const char* what) {
  const ImageSize s = PngSize(path);
  if (!(s == c.size))
    throw Error(path + ": " + what + " is " + std::to_string(s.width) + "x" + std::to_string(s.height) + ", expected " +
                std::to_string(c.size.width) + "x" + std::to_string(c.size.height) + " (camera " + c.name +
                " in rig.txt)");
}

}  // namespace

Rig OpenRig(const std::string& dir) {
  Rig rig;
  rig.dir = dir;
  if (!fs::is_directory(dir)) throw Error(dir + ": rig folder not found");
  rig.cameras = ReadRigCalibration(dir + "/rig.txt");
  rig.times_s = kitti::ReadTimes(dir + "/times.txt");
  if (rig.times_s.empty()) throw Error(dir + "/times.txt: no frames");
  for (size_t i = 1; i < rig.times_s.size(); ++i)
    if (!(rig.times_s[i] > rig.times_s[i - 1]))
      throw Error(dir + "/times.txt:" + std::to_string(i + 1) + ": times must increase");
  for (auto& c : rig.cameras) {
    rig.images.push_back(ListPngs(dir + "/" + c.name));
    if (rig.images.back().size() != rig.size())
      throw Error(dir + "/" + c.name + ": " + std::to_string(rig.images.back().size()) + " images, expected " +
                  std::to_string(rig.size()) + " (one per line of times.txt)");
    for (const auto& f : rig.images.back()) CheckSize(f, c, "image");
    const std::string mask = dir + "/masks/" + c.name + ".png";
    if (fs::exists(mask)) {
      CheckSize(mask, c, "mask");
      c.mask_path = mask;
    }
  }
  if (fs::exists(dir + "/poses.txt")) {
    rig.poses = kitti::ReadPoses(dir + "/poses.txt");
    if (rig.poses.size() < rig.size())
      throw Error(dir + "/poses.txt: " + std::to_string(rig.poses.size()) + " poses, expected " +
                  std::to_string(rig.size()) + " (one per frame)");
  }
  if (fs::exists(dir + "/gps.csv")) rig.gps = kitti::ReadGpsCsv(dir + "/gps.csv");
  for (const auto& g : rig.gps)
    if (g.frame < 0 || static_cast<size_t>(g.frame) >= rig.size())
      throw Error(dir + "/gps.csv: frame " + std::to_string(g.frame) + " out of range (" + std::to_string(rig.size()) +
                  " frames)");
  return rig;
}

void WriteRigCalibration(const std::string& path, const std::vector<RigCamera>& cameras) {
  std::ofstream out(path);
  if (!out) throw Error(path + ": cannot write");
  out << "# name width height fx fy cx cy  T_rig_cam (r11 r12 r13 t1 r21 r22 r23 t2 r31 r32 r33 t3) [px, m]\n";
  char buf[64];
  for (const auto& c : cameras) {
    out << c.name << ' ' << c.size.width << ' ' << c.size.height;
    for (double v : {c.fx, c.fy, c.cx, c.cy}) {
      std::snprintf(buf, sizeof(buf), " %.17g", v);
      out << buf;
    }
    for (double v : c.T_rig_cam) {
      std::snprintf(buf, sizeof(buf), " %.17g", v);
      out << buf;
    }
    out << '\n';
  }
  if (!out) throw Error(path + ": write failed");
}

std::vector<std::vector<uint8_t>> LoadRigMasks(const Rig& rig) {
  std::vector<std::vector<uint8_t>> masks(rig.cameras.size());
  std::string why;
  for (size_t c = 0; c < rig.cameras.size(); ++c)
    if (!rig.cameras[c].mask_path.empty() && !LoadGray(rig.cameras[c].mask_path, rig.cameras[c].size, &masks[c], &why))
      throw Error(why);
  return masks;
}

void ApplyMask(const std::vector<uint8_t>& mask, std::vector<uint8_t>* pixels) {
  if (mask.empty()) return;
  const size_t n = std::min(mask.size(), pixels->size());
  for (size_t i = 0; i < n; ++i)
    if (mask[i] == 0) (*pixels)[i] = 0;
}

}  // namespace maploc::camera
