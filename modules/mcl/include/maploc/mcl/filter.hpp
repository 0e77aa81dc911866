#pragma once
// The contract every localization filter of maploc implements: paper A's road-constrained MCL
// (maploc::mcl::RoadMcl, this module) and paper B's Path-Map MCL (modules/mcl/pathmap). The node
// adapter, the evaluator (`maploc eval --mode road|pathmap|both`) and the benchmarks only talk to
// LocalizationFilter, so both filters see exactly the same inputs.
//
// Plain types only: no LCM, no threads, no clock. All poses are planar, in the map frame of the
// map module (metres, east/north of the map origin, heading counter-clockwise from east) unless a
// name says otherwise. The field meanings mirror lcmtypes/vo_delta_t, place_match_t,
// landmark_tracks_t and pose_mcl_t so the node adapter is a field-by-field copy.
#include <cstdint>
#include <any>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/odometry.hpp"

namespace maploc::mcl {

// ------------------------------------------------------------------------------------------
// Input
// ------------------------------------------------------------------------------------------

// The VO increment is maploc::OdometryIncrement (maploc/common/odometry.hpp); a zero covariance
// there means: use the filter's configured error model.

/// Best place-recognition match (paper A eqs. 3-5), the node position already in the map frame.
struct PlaceMatch {
  int64_t utime = 0;         // capture time of the query frame [us]
  int32_t node_id = -1;      // database node, -1 when no match
  double x = 0.0;            // node position, map frame [m]
  double y = 0.0;            // [m]
  double heading_rad = 0.0;  // driving direction when the node was recorded [rad]
  bool heading_known = true; // false: the filter samples both road directions
  double probability = 0.0;  // [0, 1]
  bool confident = false;    // passed the matcher's confidence test
  bool on_road = true;       // node label: on a drivable road (paper A on/off-road switching)
};

/// A position fix in the map frame (e.g. GNSS converted by the node), for paper B's Gaussian init.
struct PositionFix {
  int64_t utime = 0;
  double x = 0.0;  // [m]
  double y = 0.0;  // [m]
  Eigen::Matrix2d cov = Eigen::Matrix2d::Identity();  // [m^2]
};

/// A known start pose in the map frame (a surveyed start, the last pose of a previous run, a
/// GNSS+heading fix), with its uncertainty: the filters initialise around it while not initialised.
struct PosePrior {
  int64_t utime = 0;
  double x = 0.0;                   // [m]
  double y = 0.0;                   // [m]
  double heading_rad = 0.0;         // [rad]
  double sigma_m = 1.0;             // position standard deviation per axis [m]
  double heading_sigma_rad = 0.05;  // [rad]
};

/// One landmark in the vehicle frame: a raw detection (LANDMARK_OBS, track_id = -1) or the
/// latest measurement of a confirmed track (LANDMARK_TRACKS x_body/y_body).
struct LandmarkObservation {
  int32_t track_id = -1;
  double x_body = 0.0;  // forward [m]
  double y_body = 0.0;  // left [m]
  Eigen::Matrix2d cov = Eigen::Matrix2d::Identity();  // [m^2], vehicle frame
  int8_t class_id = 0;      // landmark_obs_t.CLASS_*
  double width_m = 0.0;     // estimated dimension [m], <= 0 unknown (paper B dimension check)
  double height_m = 0.0;    // [m], <= 0 unknown
  double existence = 1.0;   // existence probability [0, 1]
};

/// Everything the filter gets at one step. A step normally carries one VO increment; the other
/// parts are present only when a message of that kind arrived since the previous step.
struct FilterInput {
  int64_t utime = 0;  // step time = newest VO frame [us]
  bool has_vo = false;
  OdometryIncrement vo;
  bool has_place = false;
  PlaceMatch place;
  bool has_fix = false;
  PositionFix fix;
  bool has_pose_prior = false;
  PosePrior pose_prior;
  bool has_landmarks = false;
  std::vector<LandmarkObservation> landmarks;
};

// ------------------------------------------------------------------------------------------
// Output
// ------------------------------------------------------------------------------------------

/// Matches pose_mcl_t.STATE_*. Paper A's flowchart: NOT_INITIALIZED until a confident place
/// match, INITIALIZING while the cloud has not converged to one mode, OK when it has, OFF_ROAD
/// while the place label says off-road (VO alone carries the estimate), REINIT for the step in
/// which the mutual check re-initialised the filter.
enum class FilterState : int8_t {
  kNotInitialized = 0,
  kInitializing = 1,
  kOk = 2,
  kOffRoad = 3,
  kReinit = 4,
};
const char* FilterStateName(FilterState state);

/// What went wrong or happened, since construction (never reset by re-initialisation).
struct FilterCounters {
  int64_t steps = 0;
  int64_t vo_used = 0;
  int64_t vo_rejected = 0;        // NaN / Inf / absurd increments, dropped
  int64_t vo_lost = 0;            // VO reported LOST (increment not used)
  int64_t place_used = 0;
  int64_t place_rejected = 0;     // NaN or non-confident
  int64_t fix_used = 0;           // position fixes (GNSS) or start poses that initialised the filter
  int64_t landmarks_used = 0;
  int64_t landmarks_rejected = 0; // NaN / non-positive covariance
  int64_t out_of_map = 0;         // inputs or particles outside the map (clamped / dropped)
  int64_t measurement_updates = 0;
  int64_t resamples = 0;
  int64_t inits = 0;
  int64_t reinits = 0;            // mutual-check re-initialisations
  /// Filter-specific extras, appended in a fixed order (for STATS_MCL counter lists).
  std::vector<std::pair<std::string, int64_t>> extra;
};

struct FilterOutput {
  int64_t utime = 0;
  FilterState state = FilterState::kNotInitialized;
  double x = 0.0;            // vehicle position, map frame [m] (valid once initialised)
  double y = 0.0;
  double heading_rad = 0.0;  // [rad]
  Eigen::Matrix3d cov = Eigen::Matrix3d::Identity();  // (x, y, heading) of the dominant mode
  double scale_mean = 1.0;   // [m per VO unit]; 1 for stereo
  double scale_std = 0.0;
  bool on_road = true;
  int32_t num_particles = 0;
  double ess = 0.0;          // effective sample size 1 / sum w^2 [particles]
  double mode_weight = 0.0;  // weight fraction of the dominant mode [0, 1]
  int32_t reinit_count = 0;
  bool measurement_applied = false;  // a map measurement update ran in this step
  FilterCounters counters;
};

/// One particle reduced to its current vehicle pose, for display (PARTICLES) and evaluation.
struct ParticlePose {
  float x = 0.f, y = 0.f, heading_rad = 0.f;  // map frame [m, rad]
  float scale = 1.f;                          // [m per VO unit]
  float weight = 0.f;                         // normalised
};

// ------------------------------------------------------------------------------------------
// The filter
// ------------------------------------------------------------------------------------------

class LocalizationFilter {
 public:
  virtual ~LocalizationFilter() = default;
  /// "road" (paper A) or "pathmap" (paper B).
  virtual std::string Name() const = 0;
  /// One step. Never throws: bad inputs are counted in FilterOutput::counters.
  virtual FilterOutput Update(const FilterInput& input) = 0;
  /// Back to NOT_INITIALIZED (counters are kept).
  virtual void Reset() = 0;
  /// Up to max_count particles (decimated evenly when there are more), current vehicle poses.
  virtual void GetParticles(size_t max_count, std::vector<ParticlePose>* out) const = 0;
};

/// What a factory gets to build a filter: the map source and parameter overrides. Each filter
/// loads what it needs through the map module (one loader, one projection).
struct FilterContext {
  std::string osm_path;           // OSM extract of the drive
  bool has_origin = false;        // map-frame origin; false = the map module's default
  double origin_lat_deg = 0.0;
  double origin_lon_deg = 0.0;
  uint64_t seed = 1;              // RNG seed (lockstep replays are bit-identical)
  bool mono = false;              // the VO is monocular (unknown scale)
  /// The filter's parameter struct, read by the caller from its config through the one archive
  /// (runtime::ReadParams): mcl::RoadMclParams for "road", pathmap::PathMapConfig for "pathmap".
  /// Empty: the struct's defaults with `seed`. A factory throws maploc::Error on another type.
  std::any params;
  /// Optional: an already-loaded map shared between filters, by convention a
  /// std::shared_ptr<const maploc::map::Map> (modules/map) stored type-erased so this header does
  /// not depend on the map module. Keeps the evaluator from compiling the extract twice; a
  /// factory falls back to Map::Compile(osm_path, MapParams{}) when it is null.
  std::shared_ptr<const void> shared_map;
};

using FilterFactory = std::function<std::unique_ptr<LocalizationFilter>(const FilterContext&)>;

/// Registers a factory under a name ("road", "pathmap"). Called explicitly (no static
/// initialisers: static libraries would drop them). Re-registering a name replaces it.
void RegisterFilterFactory(const std::string& name, FilterFactory factory);
/// Builds a filter by name; throws maploc::Error listing the known names when unknown.
std::unique_ptr<LocalizationFilter> MakeFilter(const std::string& name, const FilterContext& ctx);
std::vector<std::string> FilterNames();

/// Registers "road" (paper A, modules/mcl, defined in road_mcl_factory.cpp).
void RegisterRoadMclFactory();
/// Registers "pathmap" (paper B): defined by modules/mcl/pathmap (library maploc_mcl_pathmap).
/// The evaluator calls it when that target exists (compile definition MAPLOC_HAVE_PATHMAP).
void RegisterPathMapFilterFactory();

}  // namespace maploc::mcl
