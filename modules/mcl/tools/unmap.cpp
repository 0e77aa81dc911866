// `--unmap M,LEN` of `maploc scenario` / `maploc eval`: the drive's OSM extract with the roads
// along stretches of the drive removed, written through libosmium, so that the filter and the
// scenario's place database (its on-road labels) both see a map that has nothing there.
#include "unmap.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include <fmt/format.h>
#include <osmium/builder/attr.hpp>
#include <osmium/io/any_input.hpp>
#include <osmium/io/any_output.hpp>
#include <osmium/memory/buffer.hpp>
#include <osmium/osm/node.hpp>
#include <osmium/osm/way.hpp>

#include "maploc/common/error.hpp"
#include "maploc/map/map.hpp"

namespace maploc::mcl {
namespace {

// Way pieces are subdivided to this spacing where they come near a cut, so a long OSM segment is
// cut where the corridor is, not at its far-away end nodes [m].
constexpr double kSubdivideM = 2.0;

// The ground-truth points of the cut stretches (every frame) and their bounding box.
struct Corridor {
  std::vector<Eigen::Vector2d> p;
  Eigen::Vector2d lo{1e18, 1e18}, hi{-1e18, -1e18};
  double radius_m = 0;

  bool Near(const Eigen::Vector2d& q) const {
    if (q.x() < lo.x() - radius_m || q.y() < lo.y() - radius_m || q.x() > hi.x() + radius_m ||
        q.y() > hi.y() + radius_m)
      return false;
    const double r2 = radius_m * radius_m;
    for (const auto& c : p)
      if ((c - q).squaredNorm() <= r2) return true;
    return false;
  }
  // Whether segment a-b can come within radius_m of the corridor's bounding box.
  bool MayTouch(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
    const double r = radius_m + kSubdivideM;
    return std::max(a.x(), b.x()) >= lo.x() - r && std::min(a.x(), b.x()) <= hi.x() + r &&
           std::max(a.y(), b.y()) >= lo.y() - r && std::min(a.y(), b.y()) <= hi.y() + r;
  }
};

Corridor MakeCorridor(const Drive& drive, const std::vector<UnmapStretch>& stretches, double radius_m) {
  Corridor c;
  c.radius_m = radius_m;
  for (size_t i = 0; i < drive.T_map_body.size(); ++i) {
    const double d = drive.distance_m[i];
    bool in = false;
    for (const UnmapStretch& s : stretches) in = in || (d >= s.start_m && d <= s.start_m + s.length_m);
    if (!in) continue;
    const Eigen::Vector2d q = drive.T_map_body[i].translation();
    c.p.push_back(q);
    c.lo = c.lo.cwiseMin(q);
    c.hi = c.hi.cwiseMax(q);
  }
  return c;
}

struct WayCopy {
  osmium::object_id_type id = 0;
  std::vector<std::pair<std::string, std::string>> tags;
  std::vector<osmium::object_id_type> refs;
};

}  // namespace

std::vector<UnmapStretch> ParseUnmap(const std::vector<std::string>& specs) {
  std::vector<UnmapStretch> out;
  for (const std::string& s : specs) {
    const size_t comma = s.find(',');
    char* e1 = nullptr;
    char* e2 = nullptr;
    UnmapStretch u;
    bool ok = comma != std::string::npos;
    if (ok) {
      const std::string a = s.substr(0, comma), b = s.substr(comma + 1);
      u.start_m = std::strtod(a.c_str(), &e1);
      u.length_m = std::strtod(b.c_str(), &e2);
      ok = !a.empty() && !b.empty() && *e1 == '\0' && *e2 == '\0' && std::isfinite(u.start_m) &&
           std::isfinite(u.length_m) && u.start_m >= 0 && u.length_m > 0;
    }
    if (!ok) throw Error("--unmap '" + s + "': expected M,LEN (metres along the drive, M >= 0, LEN > 0)");
    out.push_back(u);
  }
  return out;
}

namespace {

// Pass 1: every node's location and every highway way (their ids' maxima for the new objects).
struct Extract {
  std::unordered_map<osmium::object_id_type, osmium::Location> loc;
  std::vector<WayCopy> ways;
  osmium::object_id_type max_node = 0, max_way = 0;
};

Extract ReadExtract(const std::string& osm_in) {
  Extract x;
  try {
    osmium::io::Reader reader(osm_in, osmium::osm_entity_bits::node | osmium::osm_entity_bits::way);
    while (osmium::memory::Buffer buf = reader.read()) {
      for (const osmium::Node& n : buf.select<osmium::Node>()) {
        x.loc[n.id()] = n.location();
        x.max_node = std::max(x.max_node, n.id());
      }
      for (const osmium::Way& w : buf.select<osmium::Way>()) {
        x.max_way = std::max(x.max_way, w.id());
        if (!w.tags()["highway"]) continue;
        WayCopy c;
        c.id = w.id();
        for (const osmium::Tag& t : w.tags()) c.tags.emplace_back(t.key(), t.value());
        for (const osmium::NodeRef& r : w.nodes()) c.refs.push_back(r.ref());
        x.ways.push_back(std::move(c));
      }
    }
    reader.close();
  } catch (const std::exception& e) {
    throw Error(osm_in + ": cannot read the OSM extract for --unmap: " + e.what());
  }
  return x;
}

// One highway way: subdivided near the corridor (new nodes into nodes_out), the points inside
// it dropped, the rest kept as runs of >= 2 points (the first run keeps the way's id). Returns
// whether the way lost a part.
struct Cutter {
  const Extract& x;
  const Corridor& cor;
  const map::Map& m;
  osmium::memory::Buffer& nodes_out;
  osmium::memory::Buffer& ways_out;
  osmium::object_id_type next_node, next_way;

  Eigen::Vector2d Xy(const osmium::Location& l) const { return m.projection().Forward({l.lat(), l.lon()}); }

  // The points between two located nodes a, b (exclusive), every kSubdivideM near the corridor.
  void Subdivide(const osmium::Location& la, const osmium::Location& lb,
                 std::vector<std::pair<osmium::object_id_type, bool>>* pts) {
    const Eigen::Vector2d a = Xy(la), b = Xy(lb);
    const int n = static_cast<int>(std::ceil((b - a).norm() / kSubdivideM));
    if (n <= 1 || !cor.MayTouch(a, b)) return;
    for (int j = 1; j < n; ++j) {
      const double f = static_cast<double>(j) / n;
      const osmium::Location l(la.lon() + f * (lb.lon() - la.lon()), la.lat() + f * (lb.lat() - la.lat()));
      osmium::builder::add_node(nodes_out, osmium::builder::attr::_id(next_node), osmium::builder::attr::_version(1),
                                osmium::builder::attr::_location(l));
      pts->emplace_back(next_node++, cor.Near(a + f * (b - a)));
    }
  }

  bool Cut(const WayCopy& w) {
    std::vector<std::pair<osmium::object_id_type, bool>> pts;  // (node, inside the corridor)
    for (size_t k = 0; k < w.refs.size(); ++k) {
      const auto it = x.loc.find(w.refs[k]);
      if (it == x.loc.end() || !it->second.valid()) { pts.emplace_back(w.refs[k], false); continue; }
      if (k > 0) {
        const auto prev = x.loc.find(w.refs[k - 1]);
        if (prev != x.loc.end() && prev->second.valid()) Subdivide(prev->second, it->second, &pts);
      }
      pts.emplace_back(w.refs[k], cor.Near(Xy(it->second)));
    }
    std::vector<std::vector<osmium::object_id_type>> runs(1);
    bool any_cut = false;
    for (const auto& [id, in] : pts) {
      any_cut = any_cut || in;
      if (!in) runs.back().push_back(id);
      else if (!runs.back().empty()) runs.emplace_back();
    }
    bool first = true;
    for (const auto& run : runs) {
      if (run.size() < 2) continue;
      const osmium::object_id_type id = first ? w.id : next_way++;
      first = false;
      osmium::builder::add_way(ways_out, osmium::builder::attr::_id(id), osmium::builder::attr::_version(1),
                               osmium::builder::attr::_nodes(run), osmium::builder::attr::_tags(w.tags));
    }
    return any_cut;
  }
};

// Pass 2: the nodes as read, the new nodes, the rewritten highways, the other ways as read.
void WriteExtract(const std::string& osm_in, const std::string& osm_out, osmium::memory::Buffer nodes_out,
                  osmium::memory::Buffer ways_out) {
  try {
    osmium::io::Header header;
    header.set("generator", "maploc --unmap");
    osmium::io::Writer writer(osm_out, header, osmium::io::overwrite::allow);
    osmium::io::Reader reader(osm_in, osmium::osm_entity_bits::node);
    while (osmium::memory::Buffer buf = reader.read()) writer(std::move(buf));
    reader.close();
    writer(std::move(nodes_out));
    writer(std::move(ways_out));
    osmium::io::Reader reader2(osm_in, osmium::osm_entity_bits::way);
    osmium::memory::Buffer others{1 << 16, osmium::memory::Buffer::auto_grow::yes};
    while (osmium::memory::Buffer buf = reader2.read())
      for (const osmium::Way& w : buf.select<osmium::Way>())
        if (!w.tags()["highway"]) others.add_item(w), others.commit();
    reader2.close();
    writer(std::move(others));
    writer.close();
  } catch (const std::exception& e) {
    throw Error(osm_out + ": cannot write the cut OSM extract: " + e.what());
  }
}

}  // namespace

UnmapSummary WriteUnmappedOsm(const std::string& osm_in, const map::Map& m, const Drive& drive,
                              const std::vector<UnmapStretch>& stretches, double radius_m,
                              const std::string& osm_out) {
  UnmapSummary sum;
  sum.osm_path = osm_out;
  const Corridor cor = MakeCorridor(drive, stretches, radius_m);
  if (cor.p.empty())
    throw Error(fmt::format("--unmap: no frame of the drive ({:.0f} m long) lies in the stretches",
                            drive.distance_m.empty() ? 0.0 : drive.distance_m.back()));
  const Extract x = ReadExtract(osm_in);
  osmium::memory::Buffer nodes_out{1 << 16, osmium::memory::Buffer::auto_grow::yes};
  osmium::memory::Buffer ways_out{1 << 16, osmium::memory::Buffer::auto_grow::yes};
  Cutter cut{x, cor, m, nodes_out, ways_out, x.max_node + 1, x.max_way + 1};
  for (const WayCopy& w : x.ways) sum.ways_cut += cut.Cut(w);
  WriteExtract(osm_in, osm_out, std::move(nodes_out), std::move(ways_out));
  for (size_t i = 1; i < drive.T_map_body.size(); ++i) {
    const double d = drive.distance_m[i];
    for (const UnmapStretch& s : stretches)
      if (d >= s.start_m && d <= s.start_m + s.length_m) sum.driven_m += d - drive.distance_m[i - 1];
  }
  return sum;
}

}  // namespace maploc::mcl
