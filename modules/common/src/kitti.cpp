#include "maploc/common/kitti.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "maploc/common/error.hpp"

namespace fs = std::filesystem;

namespace maploc::kitti {
namespace {

std::ifstream OpenOrThrow(const std::string& path, const char* what) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open {} (no such file or not readable)", path, what));
  return in;
}

std::vector<double> ParseNumbers(const std::string& text, const std::string& path, int line_no) {
  std::vector<double> out;
  std::istringstream ss(text);
  std::string tok;
  while (ss >> tok) {
    try {
      size_t used = 0;
      out.push_back(std::stod(tok, &used));
      if (used != tok.size()) throw std::invalid_argument(tok);
    } catch (const std::exception&) {
      throw Error(fmt::format("{}:{}: '{}' is not a number", path, line_no, tok));
    }
  }
  return out;
}

}  // namespace

StereoCalibration ReadCalibration(const std::string& path) {
  auto in = OpenOrThrow(path, "the calibration file");
  StereoCalibration c;
  bool have0 = false, have1 = false;
  std::string line;
  for (int no = 1; std::getline(in, line); ++no) {
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = line.substr(0, colon);
    if (key != "P0" && key != "P1") continue;
    const auto v = ParseNumbers(line.substr(colon + 1), path, no);
    if (v.size() != 12)
      throw Error(fmt::format("{}:{}: {} has {} numbers, expected 12 (a 3x4 projection matrix)", path, no, key, v.size()));
    Eigen::Matrix<double, 3, 4> P;
    for (int i = 0; i < 12; ++i) P(i / 4, i % 4) = v[i];
    if (key == "P0") { c.P0 = P; have0 = true; } else { c.P1 = P; have1 = true; }
  }
  if (!have0 || !have1) throw Error(fmt::format("{}: missing {} row (expected 'P0:' and 'P1:')", path, have0 ? "P1" : "P0"));
  c.fx = c.P0(0, 0); c.fy = c.P0(1, 1); c.cx = c.P0(0, 2); c.cy = c.P0(1, 2);
  if (!(c.fx > 0) || !(c.fy > 0)) throw Error(fmt::format("{}: P0 focal length must be positive, got fx={} fy={}", path, c.fx, c.fy));
  c.baseline_m = -c.P1(0, 3) / c.P1(0, 0);
  if (!(c.baseline_m > 0)) throw Error(fmt::format("{}: P1(0,3) gives a non-positive stereo baseline {} m (is P1 the right camera?)", path, c.baseline_m));
  return c;
}

std::vector<double> ReadTimes(const std::string& path) {
  auto in = OpenOrThrow(path, "the timestamps file");
  std::vector<double> t;
  std::string line;
  for (int no = 1; std::getline(in, line); ++no) {
    const auto v = ParseNumbers(line, path, no);
    if (v.empty()) continue;
    if (v.size() != 1) throw Error(fmt::format("{}:{}: expected one timestamp [s], got {} numbers", path, no, v.size()));
    if (!t.empty() && v[0] < t.back()) throw Error(fmt::format("{}:{}: timestamp {} goes back in time (previous {})", path, no, v[0], t.back()));
    t.push_back(v[0]);
  }
  return t;
}

std::vector<Pose34> ReadPoses(const std::string& path) {
  auto in = OpenOrThrow(path, "the poses file");
  std::vector<Pose34> poses;
  std::string line;
  for (int no = 1; std::getline(in, line); ++no) {
    const auto v = ParseNumbers(line, path, no);
    if (v.empty()) continue;
    if (v.size() != 12) throw Error(fmt::format("{}:{}: expected 12 numbers (3x4 pose), got {}", path, no, v.size()));
    Pose34 p;
    for (int i = 0; i < 12; ++i) p(i / 4, i % 4) = v[i];
    poses.push_back(p);
  }
  return poses;
}

std::vector<GpsRow> ReadGpsCsv(const std::string& path) {
  auto in = OpenOrThrow(path, "the GPS file");
  std::string line;
  if (!std::getline(in, line)) throw Error(fmt::format("{}: empty file, expected a header 'frame,raw_frame,lat_deg,lon_deg,alt_m'", path));
  std::vector<std::string> cols;
  {
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cols.push_back(c);
  }
  auto col = [&](const char* name) {
    for (size_t i = 0; i < cols.size(); ++i)
      if (cols[i] == name) return static_cast<int>(i);
    throw Error(fmt::format("{}: header has no '{}' column (header: '{}')", path, name, line));
  };
  const int i_frame = col("frame"), i_lat = col("lat_deg"), i_lon = col("lon_deg"), i_alt = col("alt_m");
  std::vector<GpsRow> rows;
  for (int no = 2; std::getline(in, line); ++no) {
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) f.push_back(c);
    const int need = std::max({i_frame, i_lat, i_lon, i_alt}) + 1;
    if (static_cast<int>(f.size()) < need) throw Error(fmt::format("{}:{}: {} fields, expected at least {}", path, no, f.size(), need));
    auto num = [&](int i, const char* name) {
      try { return std::stod(f[i]); } catch (const std::exception&) {
        throw Error(fmt::format("{}:{}: field '{}' = '{}' is not a number", path, no, name, f[i]));
      }
    };
    GpsRow r;
    r.frame = static_cast<int>(num(i_frame, "frame"));
    r.lat_deg = num(i_lat, "lat_deg");
    r.lon_deg = num(i_lon, "lon_deg");
    r.alt_m = num(i_alt, "alt_m");
    if (std::abs(r.lat_deg) > 90 || std::abs(r.lon_deg) > 180)
      throw Error(fmt::format("{}:{}: latitude {} / longitude {} out of range", path, no, r.lat_deg, r.lon_deg));
    rows.push_back(r);
  }
  return rows;
}

Sequence OpenSequence(const std::string& dir) {
  Sequence s;
  s.dir = dir;
  if (!fs::is_directory(dir)) throw Error(fmt::format("{}: not a directory (expected a KITTI odometry folder with image_0/, image_1/, calib.txt, times.txt)", dir));
  s.calib = ReadCalibration((fs::path(dir) / "calib.txt").string());
  s.times_s = ReadTimes((fs::path(dir) / "times.txt").string());
  if (fs::exists(fs::path(dir) / "poses.txt")) s.poses = ReadPoses((fs::path(dir) / "poses.txt").string());
  for (size_t i = 0;; ++i) {
    const std::string name = fmt::format("{:06d}.png", i);
    const fs::path l = fs::path(dir) / "image_0" / name, r = fs::path(dir) / "image_1" / name;
    if (!fs::exists(l)) break;
    if (!fs::exists(r)) throw Error(fmt::format("{}: left image {} has no right image (expected {})", dir, l.string(), r.string()));
    s.left_images.push_back(l.string());
    s.right_images.push_back(r.string());
  }
  if (s.left_images.empty()) throw Error(fmt::format("{}: no images found (expected image_0/000000.png ...)", dir));
  if (s.times_s.size() < s.size())
    throw Error(fmt::format("{}/times.txt: {} timestamps for {} frames", dir, s.times_s.size(), s.size()));
  s.times_s.resize(s.size());
  if (!s.poses.empty()) {
    if (s.poses.size() < s.size())
      throw Error(fmt::format("{}/poses.txt: {} poses for {} frames", dir, s.poses.size(), s.size()));
    s.poses.resize(s.size());
  }
  return s;
}

}  // namespace maploc::kitti
