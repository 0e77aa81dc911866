#include "maploc/map/features.hpp"

#include <fstream>
#include <map>
#include <sstream>

#include <Eigen/LU>
#include <nanoflann.hpp>

#include "maploc/common/error.hpp"

namespace maploc::map {

struct FeatureIndex::Tree {
  struct Adaptor {
    const std::vector<MapFeature>* f;
    size_t kdtree_get_point_count() const { return f->size(); }
    double kdtree_get_pt(size_t i, size_t d) const { return (*f)[i].p_map[static_cast<int>(d)]; }
    template <class B> bool kdtree_get_bbox(B&) const { return false; }
  };
  using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>, Adaptor, 2>;
  Adaptor adaptor;
  Index index;
  explicit Tree(const std::vector<MapFeature>* f)
      : adaptor{f}, index(2, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {
    index.buildIndex();
  }
};

FeatureIndex::FeatureIndex() : FeatureIndex(std::vector<MapFeature>{}) {}

FeatureIndex::FeatureIndex(std::vector<MapFeature> features) : features_(std::move(features)) {
  // The tree points into features_; FeatureIndex copies share both through the same Tree, so
  // it must reference a stable vector: keep a private copy inside the shared state.
  auto holder = std::make_shared<std::pair<std::vector<MapFeature>, std::unique_ptr<Tree>>>();
  holder->first = features_;
  holder->second = std::make_unique<Tree>(&holder->first);
  tree_ = std::shared_ptr<const Tree>(holder, holder->second.get());
}

std::vector<FeatureNeighbour> FeatureIndex::WithinRadius(const Eigen::Vector2d& p_map, double radius_m) const {
  std::vector<FeatureNeighbour> out;
  if (features_.empty() || !(radius_m > 0.0)) return out;
  std::vector<std::pair<uint32_t, double>> matches;
  const double q[2] = {p_map.x(), p_map.y()};
  tree_->index.radiusSearch(q, radius_m * radius_m, matches, nanoflann::SearchParams(32, 0.0f, true));
  out.reserve(matches.size());
  for (const auto& m : matches) out.push_back({static_cast<int>(m.first), std::sqrt(m.second)});
  return out;
}

std::vector<FeatureNeighbour> FeatureIndex::KNearest(const Eigen::Vector2d& p_map, size_t k) const {
  std::vector<FeatureNeighbour> out;
  k = std::min(k, features_.size());
  if (k == 0) return out;
  std::vector<uint32_t> idx(k);
  std::vector<double> d2(k);
  const double q[2] = {p_map.x(), p_map.y()};
  const size_t found = tree_->index.knnSearch(q, k, idx.data(), d2.data());
  for (size_t i = 0; i < found; ++i) out.push_back({static_cast<int>(idx[i]), std::sqrt(d2[i])});
  return out;
}

FeatureNeighbour FeatureIndex::Nearest(const Eigen::Vector2d& p_map) const {
  const auto k = KNearest(p_map, 1);
  return k.empty() ? FeatureNeighbour{} : k[0];
}

std::vector<MapFeature> FeaturesFromOsm(const OsmExtract& extract, const Projection& projection, double sigma_m) {
  std::vector<MapFeature> out;
  out.reserve(extract.features.size());
  for (const OsmPointFeature& f : extract.features) {
    MapFeature m;
    m.id = f.osm_id;
    m.kind = f.kind;
    m.p_map = projection.Forward(f.ll);
    m.cov_m2 = Eigen::Matrix2d::Identity() * sigma_m * sigma_m;
    out.push_back(m);
  }
  return out;
}

namespace {
std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream ss(line);
  while (std::getline(ss, cur, ',')) {
    while (!cur.empty() && (cur.back() == '\r' || cur.back() == ' ')) cur.pop_back();
    while (!cur.empty() && cur.front() == ' ') cur.erase(cur.begin());
    out.push_back(cur);
  }
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}
}  // namespace

std::vector<MapFeature> ReadFeatureCsv(const std::string& path, const Projection& projection, double default_sigma_m) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the feature CSV");
  std::string line;
  if (!std::getline(in, line)) throw Error(path + ": empty file (expected a header line)");
  const std::vector<std::string> header = SplitCsv(line);
  std::map<std::string, int> col;
  for (size_t i = 0; i < header.size(); ++i) col[header[i]] = static_cast<int>(i);
  auto has = [&](const char* c) { return col.count(c) > 0; };
  const bool geo = has("lat_deg") && has("lon_deg");
  const bool metric = has("x_m") && has("y_m");
  if (!geo && !metric)
    throw Error(path + ": line 1: header needs lat_deg,lon_deg or x_m,y_m columns (got '" + line + "')");
  const bool cov = has("sxx_m2") && has("sxy_m2") && has("syy_m2");
  std::vector<MapFeature> out;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> f = SplitCsv(line);
    auto num = [&](const char* c) {
      const int i = col.at(c);
      if (i >= static_cast<int>(f.size()))
        throw Error(path + ": line " + std::to_string(line_no) + ": missing column '" + c + "'");
      char* end = nullptr;
      const double v = std::strtod(f[i].c_str(), &end);
      if (f[i].empty() || *end != '\0' || !std::isfinite(v))
        throw Error(path + ": line " + std::to_string(line_no) + ": column '" + c + "' = '" + f[i] +
                    "' is not a number");
      return v;
    };
    MapFeature m;
    m.id = has("id") ? static_cast<int64_t>(num("id")) : static_cast<int64_t>(out.size());
    if (has("kind") && col["kind"] < static_cast<int>(f.size())) m.kind = f[col["kind"]];
    if (geo) {
      const LatLon ll{num("lat_deg"), num("lon_deg")};
      if (!IsValidLatLon(ll))
        throw Error(path + ": line " + std::to_string(line_no) + ": lat/lon out of range");
      m.p_map = projection.Forward(ll);
    } else {
      m.p_map = {num("x_m"), num("y_m")};
    }
    if (cov) {
      m.cov_m2 << num("sxx_m2"), num("sxy_m2"), num("sxy_m2"), num("syy_m2");
      if (!(m.cov_m2(0, 0) > 0.0 && m.cov_m2.determinant() > 0.0))
        throw Error(path + ": line " + std::to_string(line_no) +
                    ": covariance sxx_m2, sxy_m2, syy_m2 is not positive definite");
    } else {
      m.cov_m2 = Eigen::Matrix2d::Identity() * default_sigma_m * default_sigma_m;
    }
    out.push_back(m);
  }
  return out;
}

}  // namespace maploc::map
