#include "maploc/vo/camera_model.hpp"

#include <cmath>
#include <set>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "maploc/common/error.hpp"
#include "maploc/common/kitti.hpp"

namespace maploc::vo {

bool CameraModel::Validate(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(std::isfinite(fx) && fx > 0) || !(std::isfinite(fy) && fy > 0))
    return fail(fmt::format("focal lengths must be positive, got fx={} fy={}", fx, fy));
  if (!std::isfinite(cx) || !std::isfinite(cy)) return fail("principal point must be finite");
  if (!(std::isfinite(baseline_m) && baseline_m > 0))
    return fail(fmt::format("baseline_m must be positive, got {}", baseline_m));
  if (width < 0 || height < 0) return fail("width/height must be >= 0 (0 = from the first frame)");
  return true;
}

CameraModel CameraModel::Resized(int new_width, int new_height) const {
  CameraModel c = *this;
  const int w0 = width > 0 ? width : new_width, h0 = height > 0 ? height : new_height;
  const double sx = double(new_width) / w0, sy = double(new_height) / h0;
  // Pixel centres: u' + 0.5 = sx (u + 0.5), the convention of cv::resize.
  c.fx = fx * sx;
  c.fy = fy * sy;
  c.cx = (cx + 0.5) * sx - 0.5;
  c.cy = (cy + 0.5) * sy - 0.5;
  c.width = new_width;
  c.height = new_height;
  return c;
}

CameraModel CameraModelFromKitti(const std::string& calib_txt) {
  const auto k = kitti::ReadCalibration(calib_txt);
  CameraModel c;
  c.fx = k.fx;
  c.fy = k.fy;
  c.cx = k.cx;
  c.cy = k.cy;
  c.baseline_m = k.baseline_m;
  std::string err;
  if (!c.Validate(&err)) throw Error(fmt::format("{}: {}", calib_txt, err));
  return c;
}

CameraModel CameraModelFromYaml(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const std::exception& e) {
    throw Error(fmt::format("{}: cannot read the camera model YAML ({})", path, e.what()));
  }
  YAML::Node node = root["camera"] ? root["camera"] : root;
  if (!node.IsMap()) throw Error(fmt::format("{}: expected a map of camera parameters", path));
  static const std::set<std::string> kKeys = {"fx", "fy", "cx", "cy", "baseline_m", "width", "height"};
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    if (!kKeys.count(key))
      throw Error(fmt::format("{}: unknown key '{}' (expected fx, fy, cx, cy, baseline_m, width, height)", path, key));
  }
  auto get = [&](const char* key, bool required) -> double {
    if (!node[key]) {
      if (required) throw Error(fmt::format("{}: missing key '{}'", path, key));
      return 0.0;
    }
    try {
      return node[key].as<double>();
    } catch (const std::exception&) {
      throw Error(fmt::format("{}: key '{}' must be a number", path, key));
    }
  };
  CameraModel c;
  c.fx = get("fx", true);
  c.fy = get("fy", true);
  c.cx = get("cx", true);
  c.cy = get("cy", true);
  c.baseline_m = get("baseline_m", true);
  c.width = static_cast<int>(get("width", false));
  c.height = static_cast<int>(get("height", false));
  std::string err;
  if (!c.Validate(&err)) throw Error(fmt::format("{}: {}", path, err));
  return c;
}

}  // namespace maploc::vo
