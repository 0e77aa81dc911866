// The `mcl` module (node adapter): VO_DELTA, PLACE_MATCH, LANDMARK_TRACKS -> POSE_MCL, PARTICLES.
// Periodic (10 Hz default); each step feeds every VO increment received since the last step to
// the filter (a FIFO, so no increment is lost) and publishes one POSE_MCL per increment (its
// utime is that frame's, so every frame has its estimate). A place match or a landmark-track set
// goes with the first VO increment whose utime is at or after its own, the frame it was measured
// on; one newer than every queued increment waits for the next step. The filter core is a
// LocalizationFilter from the factory ("road" or "pathmap"); the map is loaded once in Configure.
#include <any>
#include <cmath>
#include <filesystem>
#include <memory>

#include "maploc/common/build_paths.hpp"
#include "maploc/common/data_dir.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/gnss_fix_t.hpp"
#include "maploc/landmark_tracks_t.hpp"
#include "maploc/map/map.hpp"
#include "maploc/mcl/filter.hpp"
#include "maploc/mcl/pathmap/pathmap_config.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/particles_t.hpp"
#include "maploc/place_match_t.hpp"
#include "maploc/pose_mcl_t.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/vo_delta_t.hpp"
#include "mcl_node.hpp"
#include "maploc/common/odometry_msg.hpp"
#include "msg_convert.hpp"
#include "vo_bridge.hpp"

namespace maploc::mcl {
namespace {

using namespace maploc::runtime;

enum class FilterKind { kRoad, kPathMap };

const params::Choices<FilterKind>& FilterKindChoices() {
  static const params::Choices<FilterKind> c = {{"road", FilterKind::kRoad}, {"pathmap", FilterKind::kPathMap}};
  return c;
}

// The node's own settings; the map's are the section `map:` (map::MapParams: projection, OSM
// tags, raster), the filter's the sections `road:` (RoadMclParams) and `pathmap:`
// (pathmap::PathMapConfig), read by the same archive.
/// A known start pose (`init_pose:`): the filter initialises around it while not initialised.
struct InitPoseParams {
  bool enabled = false;
  double x = 0.0, y = 0.0;         // map frame [m]
  double heading_deg = 0.0;        // CCW from the map's x axis (east) [deg]
  double sigma_m = 1.0;            // position std per axis [m]
  double heading_sigma_deg = 3.0;  // [deg]

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("enabled", &enabled, "-", "start from this pose instead of waiting for a place match or GNSS");
    a->Visit("x", &x, "m", "map-frame east of the start");
    a->Visit("y", &y, "m", "map-frame north of the start");
    a->Visit("heading_deg", &heading_deg, "deg", "heading CCW from east");
    a->Visit("sigma_m", &sigma_m, "m", "position std per axis (0 = exact)", NonNegative());
    a->Visit("heading_sigma_deg", &heading_sigma_deg, "deg", "heading std (0 = exact)", NonNegative());
  }
};

struct MclNodeParams {
  std::string osm;                  // OSM extract of the map (required)
  FilterKind filter = FilterKind::kRoad;
  double rate_hz_nominal = 10.0;    // step rate [Hz]
  int particles_out = 200;          // particles published on PARTICLES per step (0 = none) [-]
  // Std of a track's latest measurement (x_body, y_body) in the vehicle frame [m]: the detector's
  // noise (maploc scenario: lm_noise_m 0.3). The track's own covariance is the estimate's, in the
  // odometry frame, and shrinks with every hit: not the measurement's.
  double landmark_sigma_m = 0.3;
  std::string pose_channel = "POSE_MCL";        // estimate output
  std::string particles_channel = "PARTICLES";  // decimated particle output
  map::MapParams map;               // how the OSM extract is compiled
  VoBridgeParams vo_bridge;         // motion prior over LOST / missing / overdue VO
  std::string gnss_channel = "GNSS";  // gnss_fix_t: initialises the filter (never needed after)
  InitPoseParams init_pose;

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("osm", &osm, "", "OSM extract of the map (../shared/data/... is the project's data folder)");
    a->VisitEnum("filter", &filter, FilterKindChoices(), "road (paper A) or pathmap (paper B)");
    a->Visit("rate_hz_nominal", &rate_hz_nominal, "Hz", "step rate", Positive());
    a->Visit("particles_out", &particles_out, "-", "particles published on PARTICLES per step (0 = none)", NonNegative());
    a->Visit("landmark_sigma_m", &landmark_sigma_m, "m", "std of a track's latest body-frame measurement", Positive());
    a->Visit("pose_channel", &pose_channel, "", "output channel of the estimate (a second instance needs its own)");
    a->Visit("particles_channel", &particles_channel, "", "output channel of the decimated particles");
    a->VisitStruct("map", &map, "how the OSM extract is compiled (projection, tags, raster)");
    a->VisitStruct("vo_bridge", &vo_bridge, "constant-velocity motion prior while VO is lost or silent");
    a->Visit("gnss_channel", &gnss_channel, "", "GNSS fixes that can initialise the filter (\"\" = none)");
    a->VisitStruct("init_pose", &init_pose, "a known start pose");
  }
};

class MclNode : public Module {
 public:
  void Configure(const ConfigNode& cfg) override {
    ReadParams(cfg, &p_);
    if (p_.osm.empty()) throw Error(cfg.Where("osm") + ": the OSM extract of the map is required");
    // "../shared/data/..." means the project's data folder wherever the checkout is.
    p_.osm = ResolveSharedDataPath(MAPLOC_SOURCE_DIR, p_.osm);
    if (!std::filesystem::exists(p_.osm)) throw Error(cfg.Where("osm") + ": " + p_.osm + ": file not found");
    RegisterRoadMclFactory();
#ifdef MAPLOC_HAVE_PATHMAP
    RegisterPathMapFilterFactory();
#endif
    FilterContext ctx;
    ctx.osm_path = p_.osm;
    const std::shared_ptr<const map::Map> m = LoadMapCached(p_.osm, p_.map);
    ctx.shared_map = m;
    ctx.params = ReadFilterSection(cfg);
    filter_impl_ = MakeFilter(p_.filter == FilterKind::kRoad ? "road" : "pathmap", ctx);
    in_.landmarks.reserve(256);
    particles_.reserve(p_.particles_out);
    bridge_ = VoBridge(p_.vo_bridge);
    projection_ = m->projection();
    const InitPoseParams& ip = p_.init_pose;
    if (ip.enabled) {
      const map::DistanceMap& dt = m->distance();
      const Eigen::Vector2d c = (Eigen::Vector2d(ip.x, ip.y) - dt.origin_map()) / dt.resolution_m();
      if (!(c.x() >= -0.5 && c.y() >= -0.5 && c.x() <= dt.width() - 0.5 && c.y() <= dt.height() - 0.5))
        throw Error(cfg.Child("init_pose").Where("x") + ": the start pose (" + std::to_string(ip.x) + ", " +
                    std::to_string(ip.y) + ") m lies outside the map of " + p_.osm);
      in_.pose_prior.x = ip.x;
      in_.pose_prior.y = ip.y;
      in_.pose_prior.heading_rad = ip.heading_deg * M_PI / 180.0;
      in_.pose_prior.sigma_m = ip.sigma_m;
      in_.pose_prior.heading_sigma_rad = ip.heading_sigma_deg * M_PI / 180.0;
    }
  }

  void Connect(Ports& ports) override {
    vo_ = ports.AddInput<vo_delta_t>("VO_DELTA", InputPolicy::Fifo(64));
    place_ = ports.AddInput<place_match_t>("PLACE_MATCH", InputPolicy::Latest());
    // One track set per observed frame: a fifo, so two frames in one period both reach the filter.
    tracks_ = ports.AddInput<landmark_tracks_t>("LANDMARK_TRACKS", InputPolicy::Fifo(16));
    if (!p_.gnss_channel.empty()) gnss_ = ports.AddInput<gnss_fix_t>(p_.gnss_channel, InputPolicy::Latest());
    c_gnss_rejected_ = ports.AddCounter("gnss_rejected");
    pose_ = ports.AddOutput<pose_mcl_t>(p_.pose_channel);
    parts_ = ports.AddOutput<particles_t>(p_.particles_channel);
    c_vo_rejected_ = ports.AddCounter("vo_rejected");
    c_place_rejected_ = ports.AddCounter("place_rejected");
    c_out_of_map_ = ports.AddCounter("out_of_map");
    c_reinits_ = ports.AddCounter("reinits");
    c_updates_ = ports.AddCounter("measurement_updates");
    c_bridges_ = ports.AddCounter("vo_bridged");       // increments predicted on the motion prior
    c_bridged_ms_ = ports.AddCounter("vo_bridged_ms");  // time covered by them [ms]
    c_tracks_nonfinite_ = ports.AddCounter("tracks_nonfinite");
    ports.SetPeriodic(p_.rate_hz_nominal);
  }

  StepStatus Step(const StepContext& ctx) noexcept override {
    bool stepped = false;
    FilterOutput out;
    OdometryIncrement feed[2];
    int n_feed = 0, k_feed = 0;
    // Each VO increment (and the bridge's fill-ins before or instead of it), then, when the VO
    // is overdue, one bridged increment up to now (vo_bridge.hpp). A place match or a track set
    // goes with the first increment at or after its own capture time.
    for (;;) {
      if (k_feed == n_feed) {
        k_feed = 0;
        if (vo_->Take())
          n_feed = bridge_.OnVo(OdometryFromMsg(vo_->msg()), feed);
        else if (!stepped && bridge_.OnSilence(ctx.now_us, &feed[0]))
          n_feed = 1;
        else
          break;
        if (n_feed == 0) continue;
      }
      Stopwatch sw;
      const OdometryIncrement& inc = feed[k_feed++];
      in_.utime = inc.utime;
      in_.has_vo = true;
      in_.vo = inc;
      in_.has_place = TakePlaceFor(inc.utime);
      if (in_.has_place) in_.place = ToPlaceMatch(place_->msg());
      in_.landmarks.clear();
      in_.has_landmarks = TakeTracksFor(inc.utime);
      in_.has_fix = TakeFixFor(inc.utime);
      // The start pose until the filter has initialised from it (or from anything else).
      in_.has_pose_prior = p_.init_pose.enabled && !initialised_;
      in_.pose_prior.utime = inc.utime;
      out = filter_impl_->Update(in_);
      initialised_ = initialised_ || out.state != FilterState::kNotInitialized;
      PublishPose(out, sw.ElapsedMs());
      stepped = true;
    }
    if (!stepped) return StepStatus::kIdle;
    *c_vo_rejected_ = out.counters.vo_rejected;
    *c_place_rejected_ = out.counters.place_rejected;
    *c_out_of_map_ = out.counters.out_of_map;
    *c_reinits_ = out.counters.reinits;
    *c_updates_ = out.counters.measurement_updates;
    *c_bridges_ = bridge_.bridges();
    *c_bridged_ms_ = bridge_.bridged_us() / 1000;
    if (p_.particles_out > 0) PublishParticles(out);
    return bridge_.bridging() ? StepStatus::kDegraded : StepStatus::kOk;
  }

 private:
  // True when a place match measured at or before frame `utime` is due (the newest of them; an
  // older one the mailbox overwrote is counted there). A newer one is held for a later frame.
  bool TakePlaceFor(int64_t utime) {
    if (!place_held_ && place_->Take()) place_held_ = true;
    if (!place_held_ || place_->msg().utime > utime) return false;
    place_held_ = false;
    return true;
  }

  // The newest GNSS fix measured at or before frame `utime`, in the map frame; a fix without a
  // position or with a non-finite field is counted and dropped (the real-time loop never throws).
  bool TakeFixFor(int64_t utime) {
    if (!gnss_) return false;
    if (!gnss_held_ && gnss_->Take()) gnss_held_ = true;
    if (!gnss_held_ || gnss_->msg().utime > utime) return false;
    gnss_held_ = false;
    const gnss_fix_t& g = gnss_->msg();
    const bool usable = g.fix_type != gnss_fix_t::FIX_NONE && std::isfinite(g.latitude_deg) &&
                        std::isfinite(g.longitude_deg) && std::abs(g.latitude_deg) <= 90.0 &&
                        std::abs(g.longitude_deg) <= 180.0 && std::isfinite(g.cov_enu[0]) &&
                        std::isfinite(g.cov_enu[1]) && std::isfinite(g.cov_enu[3]) && std::isfinite(g.cov_enu[4]) &&
                        g.cov_enu[0] >= 0 && g.cov_enu[4] >= 0;
    if (!usable) {
      ++*c_gnss_rejected_;
      return false;
    }
    try {
      const Eigen::Vector2d p = projection_.Forward({g.latitude_deg, g.longitude_deg});
      in_.fix.utime = g.utime;
      in_.fix.x = p.x();
      in_.fix.y = p.y();
      in_.fix.cov << g.cov_enu[0], g.cov_enu[1], g.cov_enu[3], g.cov_enu[4];
    } catch (...) {
      ++*c_gnss_rejected_;
      return false;
    }
    return true;
  }

  // The same for landmark tracks (a fifo): every set due at `utime` is converted in order, so
  // in_.landmarks holds the newest of them. A set newer than the frame is held.
  bool TakeTracksFor(int64_t utime) {
    bool due = false;
    while (true) {
      if (!tracks_held_) {
        if (!tracks_->Take()) return due;
        tracks_held_ = true;
      }
      if (tracks_->msg().utime > utime) return due;
      tracks_held_ = false;
      FillLandmarks(tracks_->msg());
      due = true;
    }
  }

  /// The tracks' latest measurements as filter observations. NaN x_body/y_body is the landmarks
  /// module's "not observed in this scan" (skipped); any other non-finite field the filter reads
  /// (an infinite position, a NaN width or existence) is skipped and counted.
  void FillLandmarks(const landmark_tracks_t& t) noexcept {
    in_.landmarks.clear();
    for (int i = 0; i < t.num && in_.landmarks.size() < in_.landmarks.capacity(); ++i) {
      if (std::isnan(t.x_body[i]) || std::isnan(t.y_body[i])) continue;  // not observed in this scan
      if (!std::isfinite(t.x_body[i]) || !std::isfinite(t.y_body[i]) || !std::isfinite(t.width[i]) ||
          !std::isfinite(t.existence[i])) {
        ++*c_tracks_nonfinite_;
        continue;
      }
      LandmarkObservation o;
      o.track_id = t.track_id[i];
      o.x_body = t.x_body[i];
      o.y_body = t.y_body[i];
      o.cov = Eigen::Matrix2d::Identity() * (p_.landmark_sigma_m * p_.landmark_sigma_m);
      o.class_id = t.class_id[i];
      o.width_m = t.width[i];
      o.existence = t.existence[i];
      in_.landmarks.push_back(o);
    }
  }

  void PublishPose(const FilterOutput& out, double step_ms) {
    const bool bridging = bridge_.bridging();
    pose_mcl_t& m = pose_->msg();
    m.utime = out.utime;
    m.state = bridging && out.state != FilterState::kNotInitialized ? pose_mcl_t::STATE_DEAD_RECKONING
                                                                    : static_cast<int8_t>(out.state);
    m.mode = p_.filter == FilterKind::kRoad ? pose_mcl_t::MODE_ROAD : pose_mcl_t::MODE_PATHMAP;
    m.x = out.x;
    m.y = out.y;
    m.heading_rad = out.heading_rad;
    if (out.counters.place_used > place_used_) bridge_.AbsoluteFix();
    place_used_ = out.counters.place_used;
    // After dead-reckoning, the filter's covariance plus the prior's own (vo_bridge.hpp).
    const Eigen::Matrix3d cov = out.cov + bridge_.PriorCovariance(out.heading_rad);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m.cov[r * 3 + c] = cov(r, c);
    m.scale_mean = static_cast<float>(out.scale_mean);
    m.scale_std = static_cast<float>(out.scale_std);
    m.on_road = out.on_road;
    m.num_particles = out.num_particles;
    m.ess = static_cast<float>(out.ess);
    m.mode_weight = static_cast<float>(out.mode_weight);
    m.reinit_count = out.reinit_count;
    m.step_ms = static_cast<float>(step_ms);
    m.measurement_applied = out.measurement_applied;
    pose_->Publish();
  }

  void PublishParticles(const FilterOutput& out) {
    filter_impl_->GetParticles(static_cast<size_t>(p_.particles_out), &particles_);
    particles_t& p = parts_->msg();
    p.utime = out.utime;
    p.total = out.num_particles;
    p.num = static_cast<int32_t>(particles_.size());
    p.x.resize(p.num); p.y.resize(p.num); p.heading.resize(p.num); p.scale.resize(p.num); p.weight.resize(p.num);
    for (int i = 0; i < p.num; ++i) {
      p.x[i] = particles_[i].x;
      p.y[i] = particles_[i].y;
      p.heading[i] = particles_[i].heading_rad;
      p.scale[i] = particles_[i].scale;
      p.weight[i] = particles_[i].weight;
    }
    parts_->Publish();
  }

  // The selected filter's section as its factory's parameter struct; the other filter's section
  // is an error (it would be silently unused).
  std::any ReadFilterSection(const ConfigNode& cfg) const {
    const bool road = p_.filter == FilterKind::kRoad;
    const char* other = road ? "pathmap" : "road";
    if (cfg.Has(other))
      throw Error(cfg.Where(other) + ": read only with filter: " + other + " (filter is " +
                  (road ? "road" : "pathmap") + ")");
    if (road) {
      RoadMclParams rp;  // the filter's defaults: the same as every command's
      ReadParams(cfg.Child("road"), &rp);
      return rp;
    }
    pathmap::PathMapConfig pm;
    ReadParams(cfg.Child("pathmap"), &pm);
    if (!pm.features_csv.empty() && !std::filesystem::exists(pm.features_csv))
      throw Error(cfg.Child("pathmap").Where("features_csv") + ": " + pm.features_csv + ": file not found");
    return pm;
  }

  MclNodeParams p_;
  std::unique_ptr<LocalizationFilter> filter_impl_;
  FilterInput in_;
  std::vector<ParticlePose> particles_;
  bool place_held_ = false, tracks_held_ = false;  // taken, not yet due (newer than the frame)
  bool gnss_held_ = false;
  bool initialised_ = false;  // the filter has left NOT_INITIALIZED once (the start pose is spent)
  Input<gnss_fix_t>* gnss_ = nullptr;
  int64_t* c_gnss_rejected_ = nullptr;
  map::Projection projection_;
  Input<vo_delta_t>* vo_ = nullptr;
  Input<place_match_t>* place_ = nullptr;
  Input<landmark_tracks_t>* tracks_ = nullptr;
  Output<pose_mcl_t>* pose_ = nullptr;
  Output<particles_t>* parts_ = nullptr;
  int64_t *c_vo_rejected_ = nullptr, *c_place_rejected_ = nullptr, *c_out_of_map_ = nullptr,
          *c_reinits_ = nullptr, *c_updates_ = nullptr;
  VoBridge bridge_;
  int64_t *c_bridges_ = nullptr, *c_bridged_ms_ = nullptr, *c_tracks_nonfinite_ = nullptr;
  int64_t place_used_ = 0;  // the filter's place_used counter at the previous step
};

}  // namespace

std::shared_ptr<const map::Map> LoadMapCached(const std::string& osm) { return LoadMapCached(osm, map::MapParams()); }

std::shared_ptr<const map::Map> LoadMapCached(const std::string& osm, const map::MapParams& mp) {
  if (!std::filesystem::exists(osm)) throw Error(osm + ": OSM extract not found");
  return std::make_shared<const map::Map>(
      map::Map::LoadOrCompile(osm, mp, std::string(MAPLOC_BINARY_DIR) + "/map-cache"));
}

void RegisterMclModule() {
  RegisterModule("mcl", "road-constrained (paper A) or Path-Map (paper B) localisation filter",
                 [] { return std::make_unique<MclNode>(); });
}

}  // namespace maploc::mcl
