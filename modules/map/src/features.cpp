#include "maploc/map/features.hpp"

#include <fstream>
#include <map>
#include <sstream>

#include <Eigen/LU>

#include "maploc/common/error.hpp"

namespace maploc::map {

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
