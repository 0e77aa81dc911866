#include "maploc/mcl/road_field.hpp"

#include <algorithm>

#include "maploc/common/error.hpp"

namespace maploc::mcl {

OwnedRoadField OwnedRoadField::FromFunction(double x0_m, double y0_m, double resolution_m,
                                            int width, int height,
                                            const std::function<float(double, double)>& f,
                                            std::function<double(double, double)> tangent) {
  if (width < 2 || height < 2 || !(resolution_m > 0.0))
    throw Error("OwnedRoadField: grid must be at least 2 x 2 cells with a positive resolution");
  OwnedRoadField out;
  out.dist_m.resize(static_cast<size_t>(width) * height);
  for (int iy = 0; iy < height; ++iy)
    for (int ix = 0; ix < width; ++ix)
      out.dist_m[static_cast<size_t>(iy) * width + ix] =
          f(x0_m + ix * resolution_m, y0_m + iy * resolution_m);
  out.field.dist_m = out.dist_m.data();
  out.field.width = width;
  out.field.height = height;
  out.field.x0_m = x0_m;
  out.field.y0_m = y0_m;
  out.field.resolution_m = resolution_m;
  out.field.tangent_heading_rad = std::move(tangent);
  return out;
}

OwnedRoadField OwnedRoadField::Crop(const RoadField& src, int ix0, int iy0, int width, int height) {
  ix0 = std::clamp(ix0, 0, src.width - 2);
  iy0 = std::clamp(iy0, 0, src.height - 2);
  width = std::clamp(width, 2, src.width - ix0);
  height = std::clamp(height, 2, src.height - iy0);
  OwnedRoadField out;
  out.dist_m.resize(static_cast<size_t>(width) * height);
  for (int iy = 0; iy < height; ++iy)
    std::copy_n(src.dist_m + static_cast<size_t>(iy0 + iy) * src.width + ix0, width,
                out.dist_m.begin() + static_cast<size_t>(iy) * width);
  out.field = src;
  out.field.dist_m = out.dist_m.data();
  out.field.width = width;
  out.field.height = height;
  out.field.x0_m = src.x0_m + ix0 * src.resolution_m;
  out.field.y0_m = src.y0_m + iy0 * src.resolution_m;
  return out;
}

}  // namespace maploc::mcl
