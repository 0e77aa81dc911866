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
  auto fail = [&](const std::string& m) {
    if (error) *error = "sim features: " + m;
    return false;
  };
  if (!(spacing_m > 0.5)) return fail(fmt::format("spacing_m {} must be > 0.5 m", spacing_m));
  if (!(spacing_jitter >= 0.0 && spacing_jitter < 1.0)) return fail(fmt::format("spacing_jitter {} must be in [0, 1)", spacing_jitter));
  if (!(offset_min_m >= 0.0 && offset_max_m >= offset_min_m))
    return fail(fmt::format("offset {}..{} m: expected 0 <= min <= max", offset_min_m, offset_max_m));
  if (!(sigma_m > 0.0)) return fail(fmt::format("sigma_m {} must be > 0", sigma_m));
  if (!(tree_fraction >= 0.0 && tree_fraction <= 1.0)) return fail(fmt::format("tree_fraction {} must be in [0, 1]", tree_fraction));
  if (!(clear_of_drive_m >= 0.0)) return fail("clear_of_drive_m must be >= 0");
  if (!(max_snap_m > 0.0)) return fail("max_snap_m must be > 0");
  return true;
}

std::string SimFeatureParams::Describe() const {
  return fmt::format("spacing_m={} spacing_jitter={} offset_m={}..{} (beyond the kerb) sigma_m={} tree_fraction={} "
                     "clear_of_drive_m={} max_snap_m={} seed={}",
                     spacing_m, spacing_jitter, offset_min_m, offset_max_m, sigma_m, tree_fraction, clear_of_drive_m,
                     max_snap_m, seed);
}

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
  // ---- segments the drive uses (heading-aware snap, one pose per metre is plenty) ----
  std::set<int> used;
  map::HeadingMetric metric;
  metric.respect_oneway = false;  // a car may drive a oneway against its tag in the GT
  Eigen::Vector2d last(1e18, 1e18);
  for (const auto& q : drive) {
    const Eigen::Vector2d pq = q.head<2>();
    if ((pq - last).norm() < 1.0) continue;
    last = pq;
    const map::SegmentHit hit = roads.NearestSegment(pq, q.z(), metric);
    if (hit.valid() && hit.distance_m <= p.max_snap_m) used.insert(hit.segment);
  }
  st.used_segments = static_cast<int>(used.size());

  // Brute-force distance to the drive, on the drive thinned to 1 m (features x poses is small).
  std::vector<Eigen::Vector2d> thin;
  for (const auto& q : drive)
    if (thin.empty() || (q.head<2>() - thin.back()).norm() >= 1.0) thin.push_back(q.head<2>());
  auto near_drive = [&](const Eigen::Vector2d& x) {
    if (p.clear_of_drive_m <= 0.0) return false;
    const double r2 = p.clear_of_drive_m * p.clear_of_drive_m;
    for (const auto& t : thin)
      if ((t - x).squaredNorm() < r2) return true;
    return false;
  };

  std::mt19937_64 rng(p.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const auto& segs = roads.segments();
  const auto& ways = roads.ways();
  for (int s : used) {  // std::set: deterministic order for a given seed
    const map::RoadSegment& sg = segs[s];
    st.used_length_m += sg.length_m;
    const Eigen::Vector2d left(-sg.tangent.y(), sg.tangent.x());
    const double kerb = ways[sg.way].half_width_m;
    for (int side : {+1, -1}) {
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
