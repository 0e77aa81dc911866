#pragma once
// PathMapFilter: paper B's Path-Map MCL (pathmap_mcl.hpp) behind the shared
// maploc::mcl::LocalizationFilter interface, so the node, `maploc eval --mode pathmap` and the
// benchmarks drive it exactly like paper A's filter.
//
// Input mapping: VO_DELTA -> odometry step (mono increments scaled by the VO's ground-plane scale,
// paper B has no scale estimation); PositionFix -> Gaussian initialization (paper B, III-C.3);
// a confident PlaceMatch serves as the "global position" of that initialization when no fix is
// available; landmarks (LANDMARK_OBS / LANDMARK_TRACKS, vehicle frame) -> landmark likelihood.
// Optional and not in paper B: paper A's mutual check (re-initialize from place matches that
// disagree with the estimate), so that both modes see and use the same inputs.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "maploc/mcl/filter.hpp"
#include "maploc/mcl/pathmap/pathmap_mcl.hpp"

namespace maploc::pathmap {

struct PathMapFilterParams {
  PathMapMclParams mcl;
  PathIndexParams index;
  bool init_from_fix = true;       // Gaussian init from a PositionFix (paper B)
  bool init_from_place = true;     // ... or from a confident place match
  double place_init_sigma_m = 7.0;  // std of the place-match position [m]
  bool init_uniform = false;       // uniform along the Path-Map at the first step (paper B)
  bool mutual_check = true;        // paper A's re-initialization from disagreeing place matches
  double mutual_check_eps_m = 25.0;  // [m]
  /// Not in paper B: confident place matches also weigh the particles (robust Gaussian, see
  /// PathMapMcl::ApplyPositionLikelihood), so both modes use the same inputs. Off = paper B.
  bool place_updates = true;
  double place_sigma_m = 4.0;      // std of a place match's position [m]
  int mutual_check_count = 3;      // consecutive disagreeing confident matches [-]
  double ok_mode_weight = 0.6;     // INITIALIZING -> OK once the dominant mode holds this [0, 1]
  double min_landmark_existence = 0.5;  // tracks below are ignored [0, 1]
  double max_vo_step_m = 10.0;     // larger single-frame increments are rejected [m]
  double mono_default_scale = 1.0;  // mono without ground-plane scale [m per VO unit]

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->VisitStruct("mcl", &mcl, "the pose-particle Path-Map MCL (paper B)");
    a->VisitStruct("index", &index, "Path-Map look-ups");
    a->Visit("init_from_fix", &init_from_fix, "-", "Gaussian init from a position fix (paper B)");
    a->Visit("init_from_place", &init_from_place, "-", "... or from a confident place match");
    a->Visit("place_init_sigma_m", &place_init_sigma_m, "m", "std of the place-match position at init", Positive());
    a->Visit("init_uniform", &init_uniform, "-", "uniform along the Path-Map at the first step (paper B)");
    a->Visit("mutual_check", &mutual_check, "-", "paper A's re-initialization from disagreeing place matches");
    a->Visit("mutual_check_eps_m", &mutual_check_eps_m, "m", "epsilon of the mutual check", Positive());
    a->Visit("place_updates", &place_updates, "-", "confident place matches also weigh the particles (off = paper B)");
    a->Visit("place_sigma_m", &place_sigma_m, "m", "std of a place match's position", Positive());
    a->Visit("mutual_check_count", &mutual_check_count, "-", "consecutive disagreeing confident matches", AtLeast(1));
    a->Visit("ok_mode_weight", &ok_mode_weight, "-", "INITIALIZING -> OK once the dominant mode holds this", Fraction());
    a->Visit("min_landmark_existence", &min_landmark_existence, "-", "tracks below are ignored", Fraction());
    a->Visit("max_vo_step_m", &max_vo_step_m, "m", "larger single-frame increments are rejected", Positive());
    a->Visit("mono_default_scale", &mono_default_scale, "m/unit", "mono without ground-plane scale", Positive());
  }
  /// Ranges (Serialize) and search_radius_m >= distance_truncation_m.
  bool Validate(std::string* error) const;
};

class PathMapFilter : public mcl::LocalizationFilter {
 public:
  PathMapFilter(const PathMapFilterParams& params, std::shared_ptr<const PathMapIndex> map);
  std::string Name() const override { return "pathmap"; }
  mcl::FilterOutput Update(const mcl::FilterInput& input) override;
  void Reset() override;
  void GetParticles(size_t max_count, std::vector<mcl::ParticlePose>* out) const override;

  const PathMapMcl& core() const { return mcl_; }

 private:
  void InitFromPlace(const mcl::PlaceMatch& place);
  // Pieces of Update: inputs (bad ones counted, never thrown), then the output.
  void UseFix(const mcl::PositionFix& fix);
  void UsePosePrior(const mcl::PosePrior& pose);
  void UsePlace(const mcl::PlaceMatch& place);
  void MutualCheck(const mcl::PlaceMatch& place);
  OdometryStep StepFromVo(const mcl::FilterInput& in);
  mcl::FilterOutput Output(const mcl::FilterInput& in, const PathMapEstimate& est, int64_t updates_before);

  PathMapFilterParams params_;
  std::shared_ptr<const PathMapIndex> map_;
  PathMapMcl mcl_;
  mcl::FilterCounters counters_;
  std::vector<LandmarkObs> landmarks_;
  int disagree_count_ = 0;
  double disagree_x_ = 0.0, disagree_y_ = 0.0;  // last disagreeing place match [m]
  bool reinit_this_step_ = false;
  bool on_road_ = true;
};

/// The usable landmarks of a filter input for the landmark likelihood: existence >= min_existence,
/// finite, positive-definite covariance (else counted in *rejected); at most out->capacity() of
/// them (no allocation); *used counts the kept ones.
void SelectLandmarks(const std::vector<mcl::LandmarkObservation>& in, double min_existence,
                     std::vector<LandmarkObs>* out, int64_t* used, int64_t* rejected);

/// Registers the "pathmap" factory with maploc::mcl::RegisterFilterFactory. The factory takes a
/// PathMapConfig in FilterContext::params (pathmap_config.hpp; empty: its defaults seeded with
/// FilterContext::seed) and the map from FilterContext (shared_map, else osm_path).
void RegisterPathMapFilter();

}  // namespace maploc::pathmap
