#include "camera_file.hpp"

#include <vector>

#include "maploc/common/error.hpp"
#include "maploc/common/strings.hpp"
#include "maploc/runtime/params.hpp"

namespace maploc::vo {
namespace {
// The keys a struct lists in its Serialize.
struct KeyArchive {
  std::vector<std::string> keys;
  template <typename T>
  void Visit(const char* name, T*, const char*, const char*, params::Range = {}) { keys.emplace_back(name); }
};
}  // namespace

CameraModel CameraModelFromYaml(const std::string& path) {
  const runtime::ConfigNode root = runtime::ConfigNode::LoadFile(path);
  const runtime::ConfigNode node = root.Has("camera") ? root.Child("camera") : root;
  // Unknown keys first (a misspelt key also shows up as a missing one).
  CameraModel c;
  KeyArchive known;
  c.Serialize(&known);
  for (const std::string& key : node.Keys()) {
    bool ok = false;
    for (const std::string& k : known.keys) ok = ok || k == key;
    if (!ok)
      throw Error(node.Where(key) + ": unknown key '" + key + "' (did you mean '" + ClosestName(key, known.keys) + "'?)");
  }
  for (const char* key : {"fx", "fy", "cx", "cy", "baseline_m"})
    if (!node.Has(key)) throw Error(path + ": missing key '" + key + "'");
  runtime::ReadParams(node, &c);
  root.CheckAllUsed();
  std::string err;
  if (!c.Validate(&err)) throw Error(path + ": " + err);
  return c;
}

}  // namespace maploc::vo
