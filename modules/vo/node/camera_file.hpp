#pragma once
// The camera model file of the vo node and tools: a YAML file with the fields of CameraModel
// (fx, fy, cx, cy, baseline_m required; width, height optional), either at the top level or under
// a `camera:` map, read strictly through the one parameter archive (runtime/params.hpp).
#include <string>

#include "maploc/vo/camera_model.hpp"

namespace maploc::vo {

/// Throws maploc::Error naming the file and the key on an unknown or missing key, a value that is
/// not a number and an invalid model.
CameraModel CameraModelFromYaml(const std::string& yaml_path);

}  // namespace maploc::vo
