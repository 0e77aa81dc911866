#include "maploc/sim/sim_features.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <set>

#include <fmt/format.h>

#include "maploc/common/error.hpp"
#include "maploc/map/projection.hpp"
#include "maploc/map/road_network.hpp"

namespace maploc::mcl {

bool SimFeatureParams::Validate(std::string* error) const {
  std::string e = params::Check(*this);
  if (e.empty() && !(offset_max_m >= offset_min_m))
    e = fmt::format("offset {}..{} m: expected 0 <= min <= max", offset_min_m, offset_max_m);
  if (e.empty()) return true;
  if (error) *error = "sim features: " + e;
  return false;
}

std::string SimFeatureParams::Describe() const {
  return fmt::format("spacing_m={} spacing_jitter={} offset_m={}..{} (beyond the kerb) sigma_m={} tree_fraction={} "
                     "clear_of_drive_m={} max_snap_m={} seed={}",
                     spacing_m, spacing_jitter, offset_min_m, offset_max_m, sigma_m, tree_fraction, clear_of_drive_m,
                     max_snap_m, seed);
}

namespace {

// The road segments the drive uses (heading-aware snap, one pose per metre is plenty).
std::set<int> SegmentsOfDrive(const map::RoadNetwork& roads, const std::vector<Eigen::Vector3d>& drive, double max_snap_m) {
  std::set<int> used;
  map::HeadingMetric metric;
  metric.respect_oneway = false;  // a car may drive a oneway against its tag in the GT
  Eigen::Vector2d last(1e18, 1e18);
  for (const auto& q : drive) {
    const Eigen::Vector2d pq = q.head<2>();
    if ((pq - last).norm() < 1.0) continue;
    last = pq;
    const map::SegmentHit hit = roads.NearestSegment(pq, q.z(), metric);
    if (hit.valid() && hit.distance_m <= max_snap_m) used.insert(hit.segment);
  }
  return used;
}

// Brute-force distance to the drive, on the drive thinned to 1 m (features x poses is small).
class DriveClearance {
 public:
  DriveClearance(const std::vector<Eigen::Vector3d>& drive, double clear_m) : clear_m_(clear_m) {
    for (const auto& q : drive)
      if (thin_.empty() || (q.head<2>() - thin_.back()).norm() >= 1.0) thin_.push_back(q.head<2>());
  }
  bool operator()(const Eigen::Vector2d& x) const {
    if (clear_m_ <= 0.0) return false;
    const double r2 = clear_m_ * clear_m_;
    for (const auto& t : thin_)
      if ((t - x).squaredNorm() < r2) return true;
    return false;
  }

 private:
  double clear_m_;
  std::vector<Eigen::Vector2d> thin_;
};

// The features of one side (+1 left, -1 right) of segment s, minus those inside another road or
// too close to the drive.
void PlaceAlongSide(const map::RoadNetwork& roads, int s, int side, const SimFeatureParams& p,
                    const DriveClearance& near_drive, std::mt19937_64* rng_ptr, SimFeatureStats* st_ptr,
                    std::vector<SimFeature>* out_ptr) {
  std::mt19937_64& rng = *rng_ptr;
  SimFeatureStats& st = *st_ptr;
  std::vector<SimFeature>& out = *out_ptr;
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const auto& segs = roads.segments();
  const auto& ways = roads.ways();
  const map::RoadSegment& sg = segs[s];
  const Eigen::Vector2d left(-sg.tangent.y(), sg.tangent.x());
  const double kerb = ways[sg.way].half_width_m;
  double along = u01(rng) * p.spacing_m;
  while (along < sg.length_m) {
    const double off = p.offset_min_m + (p.offset_max_m - p.offset_min_m) * u01(rng);
    const bool tree = u01(rng) < p.tree_fraction;
    const double w = tree ? 0.2 + 0.6 * u01(rng) : 0.1 + 0.2 * u01(rng);
    const double h = tree ? 4.0 + 11.0 * u01(rng) : 3.0 + 6.0 * u01(rng);
    const double gap = p.spacing_m * (1.0 - p.spacing_jitter + 2.0 * p.spacing_jitter * u01(rng));
    SimFeature f;
    f.p_map = sg.p_a + along * sg.tangent + side * (kerb + off) * left;
    f.kind = tree ? "natural=tree" : "highway=street_lamp";
    f.width_m = w;
    f.height_m = h;
    f.segment = s;
    f.side = side;
    f.offset_beyond_kerb_m = off;
    along += gap;
    ++st.candidates;
    // Inside another road (or its kerb strip): e.g. across an intersection.
    const map::SegmentHit hit = roads.NearestSegment(f.p_map);
    if (hit.valid() && hit.segment != s &&
        hit.distance_m < ways[segs[hit.segment].way].half_width_m + p.offset_min_m - 1e-9) {
      ++st.dropped_other_road;
      continue;
    }
    if (near_drive(f.p_map)) {
      ++st.dropped_near_drive;
      continue;
    }
    out.push_back(f);
  }
}

}  // namespace

std::vector<SimFeature> GenerateRoadsideFeatures(const map::RoadNetwork& roads,
                                                 const std::vector<Eigen::Vector3d>& drive,
                                                 const SimFeatureParams& p, SimFeatureStats* stats_out) {
  std::string err;
  if (!p.Validate(&err)) throw Error(err);
  SimFeatureStats st;
  std::vector<SimFeature> out;
  if (roads.empty() || drive.empty()) {
    if (stats_out) *stats_out = st;
    return out;
  }
  const std::set<int> used = SegmentsOfDrive(roads, drive, p.max_snap_m);
  st.used_segments = static_cast<int>(used.size());

  const DriveClearance near_drive(drive, p.clear_of_drive_m);

  std::mt19937_64 rng(p.seed);
  for (int s : used) {  // std::set: deterministic order for a given seed
    st.used_length_m += roads.segments()[s].length_m;
    for (int side : {+1, -1}) PlaceAlongSide(roads, s, side, p, near_drive, &rng, &st, &out);
  }
  if (stats_out) *stats_out = st;
  return out;
}

void WriteSimFeatureCsv(const std::string& path, const std::vector<SimFeature>& features,
                        const map::Projection& projection, const SimFeatureParams& p, const std::string& comment) {
  std::ofstream o(path);
  if (!o) throw Error(path + ": cannot open the feature CSV for writing");
  // map::ReadFeatureCsv takes the first line as the header and skips '#' lines after it.
  o << "id,kind,lat_deg,lon_deg,sxx_m2,sxy_m2,syy_m2,width_m,height_m\n";
  o << "# simulated roadside features (maploc scenario-features), NOT real data: " << comment << "; "
    << p.Describe() << "\n";
  const double v = p.sigma_m * p.sigma_m;
  for (size_t i = 0; i < features.size(); ++i) {
    const SimFeature& f = features[i];
    const map::LatLon ll = projection.Reverse(f.p_map);
    o << fmt::format("{},{},{:.9f},{:.9f},{:.6g},0,{:.6g},{:.3f},{:.3f}\n", i + 1, f.kind, ll.lat_deg, ll.lon_deg, v, v,
                     f.width_m, f.height_m);
  }
  if (!o) throw Error(path + ": write failed");
}

bool FeatureCsvIsSimulated(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the feature CSV");
  std::string line;
  for (int i = 0; i < 5 && std::getline(in, line); ++i)
    if (!line.empty() && line[0] == '#' && line.find("simulated") != std::string::npos) return true;
  return false;
}

}  // namespace maploc::mcl
