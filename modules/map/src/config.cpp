// Strict YAML loading of MapParams (STYLE.md: an unknown key stops start-up with the file, the key
// and the closest valid name).
#include <algorithm>
#include <set>

#include <yaml-cpp/yaml.h>

#include "maploc/common/error.hpp"
#include "maploc/common/strings.hpp"
#include "maploc/map/map.hpp"

namespace maploc::map {
namespace {

std::string Closest(const std::string& key, const std::vector<std::string>& valid) {
  return ClosestName(key, valid);
}

class Reader {
 public:
  Reader(std::string file) : file_(std::move(file)) {}

  void CheckKeys(const YAML::Node& node, const std::string& where, const std::vector<std::string>& valid) const {
    if (!node.IsMap()) throw Error(file_ + ": '" + where + "' must be a mapping");
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      if (std::find(valid.begin(), valid.end(), key) == valid.end())
        throw Error(file_ + ": unknown key '" + (where.empty() ? "" : where + ".") + key +
                    "' (did you mean '" + Closest(key, valid) + "'?)");
    }
  }
  template <typename T>
  void Get(const YAML::Node& node, const std::string& where, const char* key, T* out) const {
    const YAML::Node v = node[key];
    if (!v) return;
    try {
      *out = v.as<T>();
    } catch (const YAML::Exception&) {
      throw Error(file_ + ": line " + std::to_string(v.Mark().line + 1) + ": '" + where + "." + key +
                  "' has an invalid value (expected " + TypeName<T>() + ")");
    }
  }
  template <typename T> static const char* TypeName() {
    if (std::is_same<T, bool>::value) return "true or false";
    if (std::is_same<T, int>::value) return "an integer";
    if (std::is_same<T, double>::value) return "a number";
    if (std::is_same<T, std::string>::value) return "a string";
    return "a list of strings";
  }

 private:
  std::string file_;
};

}  // namespace

MapParams LoadMapParams(const std::string& yaml_path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(yaml_path);
  } catch (const YAML::BadFile&) {
    throw Error(yaml_path + ": cannot open the map configuration");
  } catch (const YAML::Exception& e) {
    throw Error(yaml_path + ": line " + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  MapParams p;
  if (root.IsNull()) return p;
  Reader r(yaml_path);
  r.CheckKeys(root, "", {"projection", "osm", "raster"});
  if (const YAML::Node n = root["projection"]) {
    r.CheckKeys(n, "projection", {"kind", "auto_origin", "origin_lat_deg", "origin_lon_deg", "utm_zone"});
    std::string kind = ToString(p.projection.kind);
    r.Get(n, "projection", "kind", &kind);
    try {
      p.projection.kind = ParseProjectionKind(kind);
    } catch (const Error& e) {
      throw Error(yaml_path + ": projection.kind: " + e.what());
    }
    r.Get(n, "projection", "auto_origin", &p.projection.auto_origin);
    r.Get(n, "projection", "origin_lat_deg", &p.projection.origin_lat_deg);
    r.Get(n, "projection", "origin_lon_deg", &p.projection.origin_lon_deg);
    r.Get(n, "projection", "utm_zone", &p.projection.utm_zone);
  }
  if (const YAML::Node n = root["osm"]) {
    r.CheckKeys(n, "osm", {"drivable_highways", "feature_tags", "lane_width_m", "default_half_width_m", "feature_sigma_m"});
    r.Get(n, "osm", "drivable_highways", &p.osm.drivable_highways);
    r.Get(n, "osm", "feature_tags", &p.osm.feature_tags);
    r.Get(n, "osm", "lane_width_m", &p.osm.lane_width_m);
    r.Get(n, "osm", "default_half_width_m", &p.osm.default_half_width_m);
    r.Get(n, "osm", "feature_sigma_m", &p.osm.feature_sigma_m);
  }
  if (const YAML::Node n = root["raster"]) {
    r.CheckKeys(n, "raster", {"resolution_m", "margin_m", "max_cells", "subpixel_correction"});
    r.Get(n, "raster", "resolution_m", &p.raster.resolution_m);
    r.Get(n, "raster", "margin_m", &p.raster.margin_m);
    r.Get(n, "raster", "max_cells", &p.raster.max_cells);
    r.Get(n, "raster", "subpixel_correction", &p.raster.subpixel_correction);
  }
  std::string why;
  if (!p.Validate(&why)) throw Error(yaml_path + ": " + why);
  return p;
}

}  // namespace maploc::map
