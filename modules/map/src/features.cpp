#include "maploc/map/features.hpp"

#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include <Eigen/LU>

#include "maploc/common/error.hpp"
#include "maploc/common/strings.hpp"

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

namespace {

/// One data row of a feature CSV, its fields addressed by the header's column names.
struct CsvRow {
  const std::string& path;
  int line_no;
  const std::map<std::string, int>& col;
  std::vector<std::string> f;

  bool Has(const char* c) const { return col.count(c) > 0; }
  /// The field, "" when the column is absent or the row is short.
  std::string Text(const char* c) const {
    const auto it = col.find(c);
    return it != col.end() && it->second < static_cast<int>(f.size()) ? f[it->second] : std::string();
  }
  std::string Where() const { return path + ":" + std::to_string(line_no) + ": "; }
  double Num(const char* c) const {
    const int i = col.at(c);
    if (i >= static_cast<int>(f.size())) throw Error(Where() + "missing column '" + c + "'");
    char* end = nullptr;
    const double v = std::strtod(f[i].c_str(), &end);
    if (f[i].empty() || *end != '\0' || !std::isfinite(v))
      throw Error(Where() + "column '" + c + "' = '" + f[i] + "' is not a number");
    return v;
  }
};

MapFeature ParseFeatureRow(const CsvRow& r, const Projection& projection, double default_sigma_m, size_t row_index) {
  MapFeature m;
  m.id = r.Has("id") ? static_cast<int64_t>(r.Num("id")) : static_cast<int64_t>(row_index);
  m.kind = r.Text("kind");
  if (r.Has("lat_deg") && r.Has("lon_deg")) {
    const LatLon ll{r.Num("lat_deg"), r.Num("lon_deg")};
    if (!IsValidLatLon(ll)) throw Error(r.Where() + "lat/lon out of range");
    m.p_map = projection.Forward(ll);
  } else {
    m.p_map = {r.Num("x_m"), r.Num("y_m")};
  }
  if (r.Has("sxx_m2") && r.Has("sxy_m2") && r.Has("syy_m2")) {
    m.cov_m2 << r.Num("sxx_m2"), r.Num("sxy_m2"), r.Num("sxy_m2"), r.Num("syy_m2");
    if (!(m.cov_m2(0, 0) > 0.0 && m.cov_m2.determinant() > 0.0))
      throw Error(r.Where() + "covariance sxx_m2, sxy_m2, syy_m2 is not positive definite");
  } else {
    m.cov_m2 = Eigen::Matrix2d::Identity() * default_sigma_m * default_sigma_m;
  }
  // Optional dimension; empty = unknown (the writer leaves it empty).
  if (!r.Text("width_m").empty()) {
    const double w = r.Num("width_m");
    if (w > 0) m.width_m = w;
  }
  return m;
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
  if (!(has("lat_deg") && has("lon_deg")) && !(has("x_m") && has("y_m")))
    throw Error(path + ":1: header needs lat_deg,lon_deg or x_m,y_m columns (got '" + line + "')");
  std::vector<MapFeature> out;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    out.push_back(ParseFeatureRow(CsvRow{path, line_no, col, SplitCsv(line)}, projection, default_sigma_m, out.size()));
  }
  return out;
}

void WriteFeatureCsv(const std::string& path, const std::vector<MapFeature>& features, const Projection& projection,
                     const std::vector<std::string>& comment_lines, const std::vector<std::string>& source) {
  auto plain = [&](const std::string& field, const char* what, size_t row) {
    if (field.find_first_of(",\r\n") != std::string::npos)
      throw Error(path + ": feature " + std::to_string(row + 1) + ": " + what + " '" + field +
                  "' holds a comma or a line break (the CSV has no quoting)");
    return field;
  };
  std::ofstream o(path);
  if (!o) throw Error(path + ": cannot write the feature CSV");
  o << "id,kind,lat_deg,lon_deg,sxx_m2,sxy_m2,syy_m2,width_m,source\n";
  for (const std::string& c : comment_lines) {
    if (c.find_first_of("\r\n") != std::string::npos) throw Error(path + ": a comment line holds a line break");
    o << "# " << c << "\n";
  }
  char ll_text[64];
  for (size_t i = 0; i < features.size(); ++i) {
    const MapFeature& f = features[i];
    const LatLon ll = projection.Reverse(f.p_map);
    std::snprintf(ll_text, sizeof(ll_text), "%.9f,%.9f", ll.lat_deg, ll.lon_deg);
    o << f.id << ',' << plain(f.kind, "kind", i) << ',' << ll_text << ',' << ShortestText(f.cov_m2(0, 0)) << ','
      << ShortestText(0.5 * (f.cov_m2(0, 1) + f.cov_m2(1, 0))) << ',' << ShortestText(f.cov_m2(1, 1)) << ','
      << (f.width_m > 0 ? ShortestText(f.width_m) : std::string()) << ','
      << (i < source.size() ? plain(source[i], "source", i) : std::string()) << '\n';
  }
  o.flush();
  if (!o) throw Error(path + ": write failed");
}

}  // namespace maploc::map
