#include "maploc/vo/camera_model.hpp"

#include <cmath>

#include <fmt/format.h>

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

}  // namespace maploc::vo
