// The `mcl` module (node adapter): VO_DELTA, PLACE_MATCH, LANDMARK_TRACKS -> POSE_MCL, PARTICLES.
// Periodic (10 Hz default); each step feeds every VO increment received since the last step to
// the filter (a FIFO, so no increment is lost), the newest place match and landmark tracks with
// the first of them. The filter core is a LocalizationFilter from the factory ("road" or
// "pathmap"); the map is loaded once in Configure.
#include <cmath>
#include <filesystem>
#include <memory>

#include "maploc/common/build_paths.hpp"
#include "maploc/common/data_dir.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/landmark_tracks_t.hpp"
#include "maploc/map/map.hpp"
#include "maploc/mcl/filter.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/particles_t.hpp"
#include "maploc/place_match_t.hpp"
#include "maploc/pose_mcl_t.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/vo_delta_t.hpp"
#include "mcl_node.hpp"
#include "maploc/common/odometry_msg.hpp"
#include "msg_convert.hpp"

namespace maploc::mcl {
namespace {

using namespace maploc::runtime;

class MclNode : public Module {
 public:
  void Configure(const ConfigNode& cfg) override {
    osm_ = cfg.Get("osm", osm_);
    filter_ = cfg.Get("filter", filter_);
    rate_hz_ = cfg.Get("rate_hz_nominal", rate_hz_);
    particles_out_ = cfg.Get("particles_out", particles_out_);
    num_particles_ = cfg.Get("num_particles", num_particles_);
    seed_ = cfg.Get("seed", seed_);
    // Std of a track's latest measurement (x_body, y_body) in the vehicle frame [m]: the
    // detector's noise (maploc scenario: lm_noise_m 0.3). The track's own covariance is the
    // estimate's, in the odometry frame, and shrinks with every hit: not the measurement's.
    landmark_sigma_m_ = cfg.Get("landmark_sigma_m", landmark_sigma_m_);
    // pathmap only: a feature CSV (simulated or surveyed) as the Path-Map's features, the same
    // file `maploc scenario --features` observed.
    features_csv_ = cfg.Get("features_csv", features_csv_);
    if (osm_.empty()) throw Error(cfg.Where("osm") + ": the OSM extract of the map is required");
    // "../shared/data/..." means the project's data folder wherever the checkout is.
    osm_ = ResolveSharedDataPath(MAPLOC_SOURCE_DIR, osm_);
    if (!std::filesystem::exists(osm_)) throw Error(cfg.Where("osm") + ": " + osm_ + ": file not found");
    if (filter_ != "road" && filter_ != "pathmap")
      throw Error(cfg.Where("filter") + ": expected road or pathmap, got '" + filter_ + "'");
    if (!(rate_hz_ > 0)) throw Error(cfg.Where("rate_hz_nominal") + ": must be > 0 [Hz]");
    if (particles_out_ < 0) throw Error(cfg.Where("particles_out") + ": must be >= 0");
    if (!(landmark_sigma_m_ > 0)) throw Error(cfg.Where("landmark_sigma_m") + ": must be > 0 [m]");
    RegisterRoadMclFactory();
#ifdef MAPLOC_HAVE_PATHMAP
    RegisterPathMapFilterFactory();
#endif
    FilterContext ctx;
    ctx.osm_path = osm_;
    ctx.seed = static_cast<uint64_t>(seed_);
    ctx.shared_map = LoadMapCached(osm_);
    ctx.params["num_particles"] = std::to_string(num_particles_);
    if (!features_csv_.empty()) {
      if (filter_ != "pathmap") throw Error(cfg.Where("features_csv") + ": only the pathmap filter uses map features");
      if (!std::filesystem::exists(features_csv_)) throw Error(cfg.Where("features_csv") + ": " + features_csv_ + ": file not found");
      ctx.params["features_csv"] = features_csv_;
    }
    filter_impl_ = MakeFilter(filter_, ctx);
    in_.landmarks.reserve(256);
    particles_.reserve(particles_out_);
  }

  void Connect(Ports& ports) override {
    vo_ = ports.AddInput<vo_delta_t>("VO_DELTA", InputPolicy::Fifo(64));
    place_ = ports.AddInput<place_match_t>("PLACE_MATCH", InputPolicy::Latest());
    tracks_ = ports.AddInput<landmark_tracks_t>("LANDMARK_TRACKS", InputPolicy::Latest());
    pose_ = ports.AddOutput<pose_mcl_t>("POSE_MCL");
    parts_ = ports.AddOutput<particles_t>("PARTICLES");
    c_vo_rejected_ = ports.AddCounter("vo_rejected");
    c_place_rejected_ = ports.AddCounter("place_rejected");
    c_out_of_map_ = ports.AddCounter("out_of_map");
    c_reinits_ = ports.AddCounter("reinits");
    c_updates_ = ports.AddCounter("measurement_updates");
    ports.SetPeriodic(rate_hz_);
  }

  StepStatus Step(const StepContext&) noexcept override {
    bool have_place = false, have_tracks = false;
    if (place_->Take()) have_place = true;
    if (tracks_->Take()) have_tracks = true;
    bool stepped = false;
    FilterOutput out;
    Stopwatch sw;
    while (vo_->Take()) {
      const vo_delta_t& v = vo_->msg();
      in_.utime = v.utime;
      in_.has_vo = true;
      in_.vo = OdometryFromMsg(v);
      in_.has_place = have_place;
      if (have_place) {
        const place_match_t& p = place_->msg();
        in_.place = ToPlaceMatch(p);
        have_place = false;
      }
      in_.has_landmarks = have_tracks;
      in_.landmarks.clear();
      if (have_tracks) {
        const landmark_tracks_t& t = tracks_->msg();
        for (int i = 0; i < t.num && in_.landmarks.size() < in_.landmarks.capacity(); ++i) {
          if (!std::isfinite(t.x_body[i]) || !std::isfinite(t.y_body[i])) continue;
          LandmarkObservation o;
          o.track_id = t.track_id[i];
          o.x_body = t.x_body[i];
          o.y_body = t.y_body[i];
          o.cov = Eigen::Matrix2d::Identity() * (landmark_sigma_m_ * landmark_sigma_m_);
          o.class_id = t.class_id[i];
          o.width_m = t.width[i];
          o.existence = t.existence[i];
          in_.landmarks.push_back(o);
        }
        have_tracks = false;
      }
      out = filter_impl_->Update(in_);
      stepped = true;
    }
    if (!stepped) return StepStatus::kIdle;
    *c_vo_rejected_ = out.counters.vo_rejected;
    *c_place_rejected_ = out.counters.place_rejected;
    *c_out_of_map_ = out.counters.out_of_map;
    *c_reinits_ = out.counters.reinits;
    *c_updates_ = out.counters.measurement_updates;
    pose_mcl_t& m = pose_->msg();
    m.utime = out.utime;
    m.state = static_cast<int8_t>(out.state);
    m.mode = filter_ == "road" ? pose_mcl_t::MODE_ROAD : pose_mcl_t::MODE_PATHMAP;
    m.x = out.x;
    m.y = out.y;
    m.heading_rad = out.heading_rad;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m.cov[r * 3 + c] = out.cov(r, c);
    m.scale_mean = static_cast<float>(out.scale_mean);
    m.scale_std = static_cast<float>(out.scale_std);
    m.on_road = out.on_road;
    m.num_particles = out.num_particles;
    m.ess = static_cast<float>(out.ess);
    m.mode_weight = static_cast<float>(out.mode_weight);
    m.reinit_count = out.reinit_count;
    m.step_ms = static_cast<float>(sw.ElapsedMs());
    pose_->Publish();
    if (particles_out_ > 0) {
      filter_impl_->GetParticles(static_cast<size_t>(particles_out_), &particles_);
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
    return StepStatus::kOk;
  }

 private:
  std::string osm_, filter_ = "road", features_csv_;
  double rate_hz_ = 10.0, landmark_sigma_m_ = 0.3;
  int particles_out_ = 200, num_particles_ = 1000, seed_ = 1;
  std::unique_ptr<LocalizationFilter> filter_impl_;
  FilterInput in_;
  std::vector<ParticlePose> particles_;
  Input<vo_delta_t>* vo_ = nullptr;
  Input<place_match_t>* place_ = nullptr;
  Input<landmark_tracks_t>* tracks_ = nullptr;
  Output<pose_mcl_t>* pose_ = nullptr;
  Output<particles_t>* parts_ = nullptr;
  int64_t *c_vo_rejected_ = nullptr, *c_place_rejected_ = nullptr, *c_out_of_map_ = nullptr,
          *c_reinits_ = nullptr, *c_updates_ = nullptr;
};

}  // namespace

std::shared_ptr<const map::Map> LoadMapCached(const std::string& osm) {
  if (!std::filesystem::exists(osm)) throw Error(osm + ": OSM extract not found");
  map::MapParams mp;
  return std::make_shared<const map::Map>(
      map::Map::LoadOrCompile(osm, mp, std::string(MAPLOC_BINARY_DIR) + "/map-cache"));
}

void RegisterMclModule() {
  RegisterModule("mcl", "road-constrained (paper A) or Path-Map (paper B) localisation filter",
                 [] { return std::make_unique<MclNode>(); });
}

}  // namespace maploc::mcl
