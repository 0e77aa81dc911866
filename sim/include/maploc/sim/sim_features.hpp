#pragma once
// SIMULATED roadside point features (trees, poles) along the OSM roads a drive uses, for paper B's
// landmark terms where the real extracts have almost none (59 point features near KITTI 07, none
// near 05 / 09). Everything produced here is synthetic: the CSV it writes starts (after the
// header) with a "# simulated" comment that records the generator's parameters and seed, and
// `maploc scenario/eval --features` copy that flag into the CONFIG message of the log.
//
// Model (per used road segment, per side independently):
//  - positions along the centre-line form a renewal process: first at U(0, 1) * spacing, then
//    gaps U(1 - jitter, 1 + jitter) * spacing, so the expected count is length / spacing per side;
//  - lateral offset from the centre-line = the way's half width (the kerb) + U(offset_min, offset_max);
//  - a candidate is dropped when it lies inside another road's kerb + offset_min (intersections)
//    or closer than clear_of_drive_m to the driven trajectory (the GT is not exactly on OSM);
//  - kind: tree with probability tree_fraction ("natural=tree", trunk 0.2-0.8 m, 4-15 m high),
//    else a pole ("highway=street_lamp", 0.1-0.3 m, 3-9 m high);
//  - the CSV declares an isotropic position covariance sigma_m^2 (the map's "survey" accuracy).
//    The written positions are the simulated truth (the scenario observes them); the filter is
//    told sigma_m, i.e. the map is more accurate than it claims.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/params.hpp"

namespace maploc {
namespace map { class RoadNetwork; class Projection; }
namespace mcl {

struct SimFeatureParams {
  double spacing_m = 25.0;        // mean spacing along the road, per side [m]
  double spacing_jitter = 0.5;    // gaps U(1 - j, 1 + j) * spacing [-], in [0, 1)
  double offset_min_m = 1.0;      // lateral offset beyond the kerb, minimum [m]
  double offset_max_m = 4.0;      // ... maximum [m]
  double sigma_m = 0.3;           // declared map position std [m]
  double tree_fraction = 0.6;     // probability of a tree (else a pole) [-]
  double clear_of_drive_m = 2.0;  // minimum distance to the driven trajectory [m]
  double max_snap_m = 15.0;       // a drive pose uses a segment within this distance [m]
  uint64_t seed = 1;

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("spacing_m", &spacing_m, "m", "mean spacing along the road, per side", Above(0.5));
    a->Visit("spacing_jitter", &spacing_jitter, "-", "gaps U(1 - j, 1 + j) * spacing", Range{0.0, 1.0, false, true});
    a->Visit("offset_min_m", &offset_min_m, "m", "lateral offset beyond the kerb, minimum", NonNegative());
    a->Visit("offset_max_m", &offset_max_m, "m", "... maximum (>= offset_min_m)", NonNegative());
    a->Visit("sigma_m", &sigma_m, "m", "declared map position std", Positive());
    a->Visit("tree_fraction", &tree_fraction, "-", "probability of a tree (else a pole)", Fraction());
    a->Visit("clear_of_drive_m", &clear_of_drive_m, "m", "minimum distance to the driven trajectory", NonNegative());
    a->Visit("max_snap_m", &max_snap_m, "m", "a drive pose uses a segment within this distance", Positive());
    a->Visit("seed", &seed, "-", "random generator seed");
  }
  /// Ranges (Serialize) and offset_min_m <= offset_max_m.
  bool Validate(std::string* error) const;
  std::string Describe() const;   // one line "spacing_m=.. offset_m=a..b ... seed=.."
};

struct SimFeature {
  Eigen::Vector2d p_map = Eigen::Vector2d::Zero();  // [m]
  std::string kind;               // "natural=tree" | "highway=street_lamp"
  double width_m = 0, height_m = 0;
  int segment = -1;               // road segment it was placed along
  int side = 0;                   // +1 left of the segment direction, -1 right
  double offset_beyond_kerb_m = 0;
};

struct SimFeatureStats {
  int used_segments = 0;
  double used_length_m = 0;       // total length of the used segments [m]
  int candidates = 0, dropped_other_road = 0, dropped_near_drive = 0;
};

/// Places features along the segments of `roads` that the drive (map-frame poses x, y, heading)
/// uses. Throws maploc::Error on invalid params.
std::vector<SimFeature> GenerateRoadsideFeatures(const map::RoadNetwork& roads,
                                                 const std::vector<Eigen::Vector3d>& drive_xyh,
                                                 const SimFeatureParams& params,
                                                 SimFeatureStats* stats = nullptr);

/// Writes the CSV read by map::ReadFeatureCsv: header `id,kind,lat_deg,lon_deg,sxx_m2,sxy_m2,
/// syy_m2,width_m,height_m`, then `# simulated ...` with `comment` and the params. Throws
/// maploc::Error when the file cannot be written.
void WriteSimFeatureCsv(const std::string& path, const std::vector<SimFeature>& features,
                        const map::Projection& projection, const SimFeatureParams& params,
                        const std::string& comment);

/// True when a feature CSV declares itself simulated (a comment line containing "simulated"
/// within its first lines). Throws maploc::Error when the file cannot be opened.
bool FeatureCsvIsSimulated(const std::string& path);

}  // namespace mcl
}  // namespace maploc
