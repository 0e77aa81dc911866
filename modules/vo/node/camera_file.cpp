#include "camera_file.hpp"

#include "maploc/common/error.hpp"
#include "maploc/runtime/params.hpp"

namespace maploc::vo {

CameraModel CameraModelFromYaml(const std::string& path) {
  const runtime::ConfigNode root = runtime::ConfigNode::LoadFile(path);
  const runtime::ConfigNode node = root.Has("camera") ? root.Child("camera") : root;
  for (const char* key : {"fx", "fy", "cx", "cy", "baseline_m"})
    if (!node.Has(key)) throw Error(path + ": missing key '" + key + "'");
  CameraModel c;
  runtime::ReadParams(node, &c);
  root.CheckAllUsed();
  std::string err;
  if (!c.Validate(&err)) throw Error(path + ": " + err);
  return c;
}

}  // namespace maploc::vo
