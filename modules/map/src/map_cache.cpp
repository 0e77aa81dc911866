// Binary map cache: everything Map::Compile derives from an OSM file, keyed by the file's bytes
// and the parameters so a runtime start is a few memcpy's instead of a parse + EDT.
// Layout (little-endian host order, this machine only): magic, version, key, params, projection,
// roads, features, raster, end marker. Any mismatch -> maploc::Error and a recompile upstream.
#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/map/map.hpp"

namespace maploc::map {
namespace {

constexpr char kMagic[8] = {'M', 'L', 'O', 'C', 'M', 'A', 'P', '1'};
constexpr uint32_t kVersion = 1;
constexpr uint32_t kEnd = 0x21444e45;  // "END!"

class Writer {
 public:
  explicit Writer(const std::string& path) : path_(path), out_(path, std::ios::binary | std::ios::trunc) {
    if (!out_) throw Error(path + ": cannot write the map cache");
  }
  void Raw(const void* p, size_t n) { out_.write(static_cast<const char*>(p), static_cast<std::streamsize>(n)); }
  template <typename T> void Pod(const T& v) { Raw(&v, sizeof v); }
  void Str(const std::string& s) { Pod<uint64_t>(s.size()); Raw(s.data(), s.size()); }
  template <typename T> void Vec(const std::vector<T>& v) { Pod<uint64_t>(v.size()); Raw(v.data(), v.size() * sizeof(T)); }
  void StrList(const std::vector<std::string>& v) { Pod<uint64_t>(v.size()); for (const auto& s : v) Str(s); }
  void Close() {
    out_.close();
    if (!out_) throw Error(path_ + ": write failed (disk full?)");
  }

 private:
  std::string path_;
  std::ofstream out_;
};

class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw Error(path + ": cannot open the map cache");
    in_.seekg(0, std::ios::end);
    size_ = static_cast<uint64_t>(in_.tellg());
    in_.seekg(0);
  }
  void Raw(void* p, size_t n) {
    if (n > size_ - static_cast<uint64_t>(in_.tellg()) || !in_.read(static_cast<char*>(p), static_cast<std::streamsize>(n)))
      throw Error(path_ + ": truncated or corrupt map cache");
  }
  template <typename T> T Pod() { T v; Raw(&v, sizeof v); return v; }
  uint64_t Count(size_t elem) {
    const uint64_t n = Pod<uint64_t>();
    if (elem && n > size_ / elem) throw Error(path_ + ": corrupt map cache (element count " + std::to_string(n) + ")");
    return n;
  }
  std::string Str() { std::string s(Count(1), '\0'); Raw(s.data(), s.size()); return s; }
  template <typename T> std::vector<T> Vec() { std::vector<T> v(Count(sizeof(T))); Raw(v.data(), v.size() * sizeof(T)); return v; }
  std::vector<std::string> StrList() { std::vector<std::string> v(Count(8)); for (auto& s : v) s = Str(); return v; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::ifstream in_;
  uint64_t size_ = 0;
};

uint64_t HashFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the OSM file");
  uint64_t h = 1469598103934665603ull;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(buf[i])) * 1099511628211ull;
  }
  return h;
}

}  // namespace

uint64_t Map::CacheKey(const std::string& osm_path, const MapParams& params) {
  return HashFile(osm_path) ^ (params.Hash() * 0x9e3779b97f4a7c15ull);
}

void Map::Save(const std::string& path) const {
  Writer w(path);
  w.Raw(kMagic, sizeof kMagic);
  w.Pod(kVersion);
  w.Pod(source_key_);
  w.Str(source_path_);
  // params
  w.Pod(static_cast<int32_t>(params_.projection.kind));
  w.Pod(params_.projection.auto_origin);
  w.Pod(params_.projection.origin_lat_deg);
  w.Pod(params_.projection.origin_lon_deg);
  w.Pod(params_.projection.utm_zone);
  w.StrList(params_.osm.drivable_highways);
  w.StrList(params_.osm.feature_tags);
  w.Pod(params_.osm.lane_width_m);
  w.Pod(params_.osm.default_half_width_m);
  w.Pod(params_.osm.feature_sigma_m);
  w.Pod(params_.raster.resolution_m);
  w.Pod(params_.raster.margin_m);
  w.Pod(params_.raster.max_cells);
  w.Pod(params_.raster.subpixel_correction);
  // projection as built (origin resolved)
  w.Pod(projection_.origin().lat_deg);
  w.Pod(projection_.origin().lon_deg);
  w.Pod(projection_.utm_zone());
  w.Pod<uint64_t>(num_osm_nodes_);
  w.Pod<uint64_t>(num_osm_ways_);
  // roads
  w.Pod<uint64_t>(roads_.nodes().size());
  for (const RoadNode& n : roads_.nodes()) { w.Pod(n.osm_id); w.Pod(n.p_map.x()); w.Pod(n.p_map.y()); }
  w.Pod<uint64_t>(roads_.ways().size());
  for (const RoadWay& r : roads_.ways()) {
    w.Pod(r.osm_id); w.Str(r.highway); w.Str(r.name); w.Pod(r.oneway); w.Pod(r.lanes); w.Pod(r.width_m);
    w.Pod(r.half_width_m); w.Pod(r.first_segment); w.Pod(r.num_segments);
  }
  w.Pod<uint64_t>(roads_.segments().size());
  for (const RoadSegment& s : roads_.segments()) { w.Pod(s.node_a); w.Pod(s.node_b); w.Pod(s.way); }
  // features
  w.Pod<uint64_t>(features_.size());
  for (const MapFeature& f : features_.features()) {
    w.Pod(f.id); w.Str(f.kind); w.Pod(f.p_map.x()); w.Pod(f.p_map.y());
    w.Pod(f.cov_m2(0, 0)); w.Pod(f.cov_m2(0, 1)); w.Pod(f.cov_m2(1, 1));
  }
  // raster
  w.Pod(distance_.origin_map().x()); w.Pod(distance_.origin_map().y()); w.Pod(distance_.resolution_m());
  w.Pod<int32_t>(distance_.width()); w.Pod<int32_t>(distance_.height());
  w.Vec(distance_.distances_m());
  w.Vec(distance_.segment_ids());
  w.Pod(kEnd);
  w.Close();
}

Map Map::LoadCache(const std::string& path) {
  Reader r(path);
  char magic[8];
  r.Raw(magic, sizeof magic);
  if (std::memcmp(magic, kMagic, sizeof magic) != 0) throw Error(path + ": not a maploc map cache (bad magic)");
  if (r.Pod<uint32_t>() != kVersion) throw Error(path + ": map cache of another format version; recompile it");
  Map m;
  m.stats_.from_cache = true;
  m.stats_.cache_path = path;
  m.source_key_ = r.Pod<uint64_t>();
  m.source_path_ = r.Str();
  MapParams& p = m.params_;
  p.projection.kind = static_cast<ProjectionKind>(r.Pod<int32_t>());
  p.projection.auto_origin = r.Pod<bool>();
  p.projection.origin_lat_deg = r.Pod<double>();
  p.projection.origin_lon_deg = r.Pod<double>();
  p.projection.utm_zone = r.Pod<int>();
  p.osm.drivable_highways = r.StrList();
  p.osm.feature_tags = r.StrList();
  p.osm.lane_width_m = r.Pod<double>();
  p.osm.default_half_width_m = r.Pod<double>();
  p.osm.feature_sigma_m = r.Pod<double>();
  p.raster.resolution_m = r.Pod<double>();
  p.raster.margin_m = r.Pod<double>();
  p.raster.max_cells = r.Pod<double>();
  p.raster.subpixel_correction = r.Pod<bool>();
  ProjectionParams pp = p.projection;
  pp.auto_origin = false;
  pp.origin_lat_deg = r.Pod<double>();
  pp.origin_lon_deg = r.Pod<double>();
  pp.utm_zone = r.Pod<int>();
  m.projection_ = Projection::Create(pp, {});
  m.num_osm_nodes_ = r.Pod<uint64_t>();
  m.num_osm_ways_ = r.Pod<uint64_t>();
  auto& nodes = m.roads_.mutable_nodes();
  nodes.resize(r.Count(24));
  for (RoadNode& n : nodes) { n.osm_id = r.Pod<int64_t>(); const double x = r.Pod<double>(); n.p_map = {x, r.Pod<double>()}; }
  auto& ways = m.roads_.mutable_ways();
  ways.resize(r.Count(32));
  for (RoadWay& w : ways) {
    w.osm_id = r.Pod<int64_t>(); w.highway = r.Str(); w.name = r.Str(); w.oneway = r.Pod<Oneway>();
    w.lanes = r.Pod<int>(); w.width_m = r.Pod<double>(); w.half_width_m = r.Pod<double>();
    w.first_segment = r.Pod<int>(); w.num_segments = r.Pod<int>();
  }
  auto& segs = m.roads_.mutable_segments();
  segs.resize(r.Count(12));
  for (RoadSegment& s : segs) {
    s.node_a = r.Pod<int>(); s.node_b = r.Pod<int>(); s.way = r.Pod<int>();
    if (s.node_a < 0 || s.node_b < 0 || s.node_a >= static_cast<int>(nodes.size()) ||
        s.node_b >= static_cast<int>(nodes.size()) || s.way < 0 || s.way >= static_cast<int>(ways.size()))
      throw Error(path + ": corrupt map cache (segment references)");
    s.p_a = nodes[s.node_a].p_map;
    s.p_b = nodes[s.node_b].p_map;
    const Eigen::Vector2d d = s.p_b - s.p_a;
    s.length_m = d.norm();
    s.tangent = d / s.length_m;
    s.heading_rad = std::atan2(d.y(), d.x());
  }
  m.roads_.BuildIndex();
  std::vector<MapFeature> features(r.Count(40));
  for (MapFeature& f : features) {
    f.id = r.Pod<int64_t>(); f.kind = r.Str();
    const double x = r.Pod<double>();
    f.p_map = {x, r.Pod<double>()};
    const double sxx = r.Pod<double>(), sxy = r.Pod<double>(), syy = r.Pod<double>();
    f.cov_m2 << sxx, sxy, sxy, syy;
  }
  m.features_ = FeatureIndex(std::move(features));
  const double x0 = r.Pod<double>(), y0 = r.Pod<double>(), res = r.Pod<double>();
  const int w = r.Pod<int32_t>(), h = r.Pod<int32_t>();
  std::vector<float> dist = r.Vec<float>();
  std::vector<int32_t> ids = r.Vec<int32_t>();
  std::vector<Eigen::Vector2f> tangents;
  for (const RoadSegment& s : segs) tangents.push_back(s.tangent.cast<float>());
  m.distance_ = DistanceMap::FromArrays(x0, y0, res, w, h, std::move(dist), std::move(ids), std::move(tangents));
  if (r.Pod<uint32_t>() != kEnd) throw Error(path + ": corrupt map cache (end marker)");
  return m;
}

Map Map::LoadOrCompile(const std::string& osm_path, const MapParams& params, const std::string& cache_dir) {
  if (cache_dir.empty()) return Compile(osm_path, params);
  Stopwatch sw;
  const uint64_t key = CacheKey(osm_path, params);
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(key));
  const std::string stem = std::filesystem::path(osm_path).filename().string();
  const std::string path = cache_dir + "/" + stem + "-" + hex + ".maploc-map";
  if (std::filesystem::exists(path)) {
    try {
      Map m = LoadCache(path);
      if (m.source_key_ == key) {
        m.stats_.total_ms = sw.ElapsedMs();
        return m;
      }
    } catch (const Error&) {
      // corrupt or foreign entry: fall through and overwrite it
    }
  }
  Map m = Compile(osm_path, params);
  m.source_key_ = key;
  std::error_code ec;
  std::filesystem::create_directories(cache_dir, ec);
  if (ec) throw Error(cache_dir + ": cannot create the map cache folder: " + ec.message());
  // Processes (a sweep's parallel evaluations) and threads may compile the same entry at once:
  // each writes its own temporary file, and the rename (atomic on POSIX) lets the last one win;
  // all of them hold equal contents.
  static std::atomic<uint64_t> writer{0};
  const std::string tmp = path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(writer++);
  m.Save(tmp);
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    const std::string why = ec.message();
    std::filesystem::remove(tmp, ec);
    throw Error(path + ": cannot move the cache entry into place: " + why);
  }
  m.stats_.cache_path = path;
  return m;
}

}  // namespace maploc::map
