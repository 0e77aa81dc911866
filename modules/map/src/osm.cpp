#include "maploc/map/osm.hpp"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <unordered_map>

#include <osmium/handler.hpp>
#include <osmium/io/any_input.hpp>
#include <osmium/visitor.hpp>

#include "maploc/common/error.hpp"
#include "maploc/common/strings.hpp"

namespace maploc::map {
namespace {

const std::vector<std::string>& KnownHighwayValues() {
  // OSM wiki "Key:highway" (roads, links, special road types, paths, lifecycle values).
  static const std::vector<std::string> v = {
      "motorway", "trunk", "primary", "secondary", "tertiary", "unclassified", "residential",
      "motorway_link", "trunk_link", "primary_link", "secondary_link", "tertiary_link",
      "living_street", "service", "pedestrian", "track", "bus_guideway", "escape", "raceway",
      "road", "busway", "footway", "bridleway", "steps", "corridor", "path", "cycleway",
      "sidewalk", "crossing", "construction", "proposed", "platform", "elevator", "via_ferrata"};
  return v;
}

bool ParseFirstNumber(const char* text, double* out) {
  if (!text) return false;
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || !std::isfinite(v) || v <= 0.0) return false;
  // accept "7", "7.5", "7 m", "7m"; reject feet/inches notations and ranges
  while (*end == ' ') ++end;
  if (*end != '\0' && std::string(end) != "m") return false;
  *out = v;
  return true;
}

Oneway ParseOneway(const char* oneway, const char* highway, const char* junction) {
  if (oneway) {
    const std::string v(oneway);
    if (v == "yes" || v == "true" || v == "1") return Oneway::kForward;
    if (v == "-1" || v == "reverse") return Oneway::kBackward;
    return Oneway::kNo;  // "no", and time-dependent "reversible"/"alternating": both possible
  }
  // OSM defaults: motorways and roundabouts are one-way without a tag.
  const std::string h = highway ? highway : "";
  if (h == "motorway" || h == "motorway_link") return Oneway::kForward;
  if (junction && (std::string(junction) == "roundabout" || std::string(junction) == "circular"))
    return Oneway::kForward;
  return Oneway::kNo;
}

struct FeatureRule {
  std::string key, value;  // value "*" = any
  std::string text;
};

class Collector : public osmium::handler::Handler {
 public:
  Collector(const std::string& path, const OsmParams& params, OsmExtract* out)
      : path_(path), params_(params), out_(out) {
    drivable_.insert(params.drivable_highways.begin(), params.drivable_highways.end());
    for (const std::string& t : params.feature_tags) {
      const size_t eq = t.find('=');
      rules_.push_back({t.substr(0, eq), t.substr(eq + 1), t});
    }
  }

  void node(const osmium::Node& n) {
    ++out_->num_nodes;
    const osmium::Location loc = n.location();
    const LatLon ll{loc.lat_without_check(), loc.lon_without_check()};
    if (!loc.valid() || !IsValidLatLon(ll)) {
      std::ostringstream e;
      e << path_ << ": node " << n.id() << ": coordinates lat " << ll.lat_deg << ", lon "
        << ll.lon_deg << " out of range (expected lat in [-90, 90], lon in [-180, 180])";
      throw Error(e.str());
    }
    locations_[n.id()] = ll;
    if (out_->num_nodes == 1) { out_->min_ll = ll; out_->max_ll = ll; }
    out_->min_ll.lat_deg = std::min(out_->min_ll.lat_deg, ll.lat_deg);
    out_->min_ll.lon_deg = std::min(out_->min_ll.lon_deg, ll.lon_deg);
    out_->max_ll.lat_deg = std::max(out_->max_ll.lat_deg, ll.lat_deg);
    out_->max_ll.lon_deg = std::max(out_->max_ll.lon_deg, ll.lon_deg);
    if (n.tags().empty()) return;
    for (const FeatureRule& r : rules_) {
      const char* v = n.tags()[r.key.c_str()];
      if (v && (r.value == "*" || r.value == v)) {
        out_->features.push_back({n.id(), r.value == "*" ? r.key + "=" + v : r.text, ll});
        break;
      }
    }
  }

  void way(const osmium::Way& w) {
    ++out_->num_ways;
    const char* highway = w.tags()["highway"];
    if (!highway || !drivable_.count(highway)) return;
    OsmWay way;
    way.osm_id = w.id();
    way.highway = highway;
    if (const char* name = w.tags()["name"]) way.name = name;
    way.oneway = ParseOneway(w.tags()["oneway"], highway, w.tags()["junction"]);
    if (const char* lanes = w.tags()["lanes"]) {
      const int l = std::atoi(lanes);
      way.lanes = l > 0 && l < 20 ? l : 0;
    }
    double width = 0.0;
    if (ParseFirstNumber(w.tags()["width"], &width) && width < 100.0) way.width_m = width;
    way.half_width_m = way.width_m > 0.0 ? 0.5 * way.width_m
                       : way.lanes > 0   ? 0.5 * way.lanes * params_.lane_width_m
                                         : params_.default_half_width_m;
    for (const osmium::NodeRef& ref : w.nodes()) {
      const auto it = locations_.find(ref.ref());
      if (it == locations_.end()) {
        // Extracts cut at a bounding box may reference nodes outside it: split the way there.
        ++out_->num_missing_node_refs;
        Flush(&way);
        continue;
      }
      way.node_ids.push_back(ref.ref());
      way.nodes.push_back(it->second);
    }
    Flush(&way);
  }

 private:
  void Flush(OsmWay* way) {
    if (way->nodes.size() >= 2) out_->ways.push_back(*way);
    way->node_ids.clear();
    way->nodes.clear();
  }

  std::string path_;
  const OsmParams& params_;
  OsmExtract* out_;
  std::set<std::string> drivable_;
  std::vector<FeatureRule> rules_;
  std::unordered_map<int64_t, LatLon> locations_;
};

}  // namespace

std::vector<std::string> DefaultDrivableHighways() {
  return {"motorway", "trunk", "primary", "secondary", "tertiary", "unclassified", "residential",
          "service", "living_street", "motorway_link", "trunk_link", "primary_link",
          "secondary_link", "tertiary_link"};
}

bool IsKnownHighwayValue(const std::string& value) {
  const auto& v = KnownHighwayValues();
  return std::find(v.begin(), v.end(), value) != v.end();
}

bool OsmParams::Validate(std::string* error) const {
  std::ostringstream e;
  if (drivable_highways.empty()) e << "osm.drivable_highways is empty; ";
  for (const std::string& h : drivable_highways)
    if (!IsKnownHighwayValue(h))
      e << "osm.drivable_highways: '" << h << "' is not an OSM highway=* value (e.g. residential, "
        << "service, primary_link); ";
  for (const std::string& t : feature_tags) {
    const size_t eq = t.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 >= t.size())
      e << "osm.feature_tags: '" << t << "' is not 'key=value' or 'key=*'; ";
  }
  if (!(lane_width_m > 0.0 && lane_width_m < 10.0)) e << "osm.lane_width_m = " << lane_width_m << " (expected (0, 10) m); ";
  if (!(default_half_width_m > 0.0 && default_half_width_m < 50.0))
    e << "osm.default_half_width_m = " << default_half_width_m << " (expected (0, 50) m); ";
  if (!(feature_sigma_m > 0.0)) e << "osm.feature_sigma_m = " << feature_sigma_m << " (expected > 0 m); ";
  std::string msg = e.str();
  if (msg.size() >= 2) msg.resize(msg.size() - 2);  // drop the last "; "
  if (error) *error = msg;
  return msg.empty();
}

OsmExtract LoadOsm(const std::string& path, const OsmParams& params) {
  std::string why;
  if (!params.Validate(&why)) throw Error(why);
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw Error(path + ": cannot open the OSM file");
    if (probe.peek() == std::ifstream::traits_type::eof())
      throw Error(path + ": the OSM file is empty (expected OSM XML 0.6 or PBF)");
  }
  OsmExtract out;
  out.source_path = path;
  try {
    osmium::io::File file(path);
    osmium::io::Reader reader(file, osmium::osm_entity_bits::node | osmium::osm_entity_bits::way);
    Collector collector(path, params, &out);
    osmium::apply(reader, collector);
    reader.close();
  } catch (const Error&) {
    throw;
  } catch (const osmium::xml_error& e) {
    throw Error(path + ": malformed OSM XML at line " + std::to_string(e.line) + ", column " +
                std::to_string(e.column) + ": " + PrintableExcerpt(e.error_string, 160));
  } catch (const std::exception& e) {
    // libosmium quotes the offending text raw (e.g. "illegal id: '...'"): escape it.
    throw Error(path + ": cannot read as OSM (.osm XML 0.6 / .osm.pbf): " + PrintableExcerpt(e.what(), 160));
  }
  if (out.ways.empty()) {
    std::string classes;
    for (const std::string& h : params.drivable_highways) classes += (classes.empty() ? "" : ",") + h;
    throw Error(path + ": no drivable way (highway in {" + classes + "}) with >= 2 resolved nodes in the extract (" +
                std::to_string(out.num_nodes) + " nodes, " + std::to_string(out.num_ways) + " ways)");
  }
  return out;
}

}  // namespace maploc::map
