// The `graph` node: VO_DELTA, POSE_MCL, LANDMARK_TRACKS -> GraphBuilder -> POSE_SMOOTHED,
// MAP_UPDATE at a fixed 1-2 Hz (DESIGN §1). Only translation between messages and core types
// happens here; the algorithm is maploc::graph::GraphBuilder.
#include "graph_node.hpp"

#include <cstdio>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "maploc/common/data_dir.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/landmark_tracks_t.hpp"
#include "maploc/map/features.hpp"
#include "maploc/map/map.hpp"
#include "maploc/map_update_t.hpp"
#include "maploc/pose_mcl_t.hpp"
#include "maploc/pose_smoothed_t.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/common/odometry_msg.hpp"
#include "maploc/vo_delta_t.hpp"
#include "map_out.hpp"
#include "maploc/common/build_paths.hpp"

namespace maploc::graph {

using namespace maploc::runtime;

std::vector<MapFeature> ReadFeatureCsv(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Error(path + ": cannot open map feature file");
  std::vector<MapFeature> out;
  std::string line;
  int number = 0;
  while (std::getline(f, line)) {
    ++number;
    if (line.empty() || line[0] == '#' || line.rfind("id", 0) == 0) continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ss(line);
    MapFeature m;
    double sxx = 0, sxy = 0, syy = 0;
    int known = 0;
    std::string extra;
    if (!(ss >> m.id >> m.p_map.x() >> m.p_map.y() >> sxx >> sxy >> syy >> known) || (ss >> extra)) {
      throw Error(path + ":" + std::to_string(number) +
                  ": expected 7 columns id,x,y,cov_xx,cov_xy,cov_yy,cov_known");
    }
    m.cov_m2 << sxx, sxy, sxy, syy;
    Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
    c.topLeftCorner<2, 2>() = m.cov_m2;
    std::string why;
    if (!m.p_map.allFinite() || !ValidateInformation(c, 2, &why)) {
      throw Error(path + ":" + std::to_string(number) + ": feature covariance: " +
                  (why.empty() ? std::string("non-finite value") : why));
    }
    m.cov_known = known != 0;
    out.push_back(m);
  }
  return out;
}

std::vector<MapFeature> LoadFeatures(const std::string& path, const std::string& osm_path, bool cov_known,
                                     const map::MapParams& map_params) {
  std::ifstream f(path);
  if (!f) throw Error(path + ": cannot open map feature file");
  std::string header;
  std::getline(f, header);
  if (header.rfind("id,x,y,", 0) == 0) return ReadFeatureCsv(path);
  if (osm_path.empty()) {
    throw Error(path + ": a map-module feature CSV (header '" + header.substr(0, 40) +
                "') needs the graph's osm key for its projection");
  }
  const map::Map m = map::Map::Compile(ResolveSharedDataPath(MAPLOC_SOURCE_DIR, osm_path), map_params);
  std::vector<MapFeature> out;
  for (MapFeature mf : map::ReadFeatureCsv(path, m.projection(), 0.3)) {
    mf.id = static_cast<int32_t>(mf.id);  // the graph's feature ids are 32-bit (landmark estimates, MAP_UPDATE)
    mf.cov_known = cov_known;
    out.push_back(mf);
  }
  return out;
}

namespace {

struct Event {
  int64_t utime;
  int kind;  // 0 odometry, 1 global pose, 2 tracks: odometry first at equal times
  int index;
};

class GraphNode : public Module {
 public:
  void Configure(const ConfigNode& cfg) override {
    ReadParams(cfg, &p_);  // ranges are checked (file:line) as the keys are read
    std::string why;
    if (!p_.builder.Validate(&why)) throw Error(cfg.Where("builder") + ": " + why);
    std::shared_ptr<const FeatureMap> features;
    if (!p_.features_csv.empty()) {
      given_ = LoadFeatures(p_.features_csv, p_.osm, p_.features_cov_known, p_.map);
      features = std::make_shared<PointFeatureMap>(given_);
    }
    if (!p_.map_out.empty()) {
      if (p_.osm.empty()) throw Error(cfg.Where("map_out") + ": needs the graph's osm key (the map's projection to WGS84)");
      const std::filesystem::path dir = std::filesystem::path(p_.map_out).parent_path();
      if (!dir.empty() && !std::filesystem::is_directory(dir))
        throw Error(cfg.Where("map_out") + ": " + dir.string() + ": no such directory");
      projection_ = ProjectionOfOsm(p_.osm, p_.map);
    }
    builder_ = std::make_unique<GraphBuilder>(p_.builder, features);
    odo_.reserve(256);
    mcl_.reserve(256);
    tracks_.reserve(64);
    events_.reserve(600);
  }

  void Connect(Ports& ports) override {
    // Every VO step matters (covariance propagation), so fifo mailboxes; 10 Hz inputs at a
    // 1-2 Hz optimisation rate need ~10 slots, 64 leaves room for a slow solve.
    vo_in_ = ports.AddInput<vo_delta_t>(p_.vo_channel, InputPolicy::Fifo(64));
    mcl_in_ = ports.AddInput<pose_mcl_t>(p_.mcl_channel, InputPolicy::Fifo(64));
    tracks_in_ = ports.AddInput<landmark_tracks_t>(p_.tracks_channel, InputPolicy::Fifo(32));
    pose_out_ = ports.AddOutput<pose_smoothed_t>(p_.pose_channel);
    map_out_ = ports.AddOutput<map_update_t>(p_.map_update_channel);
    c_keyframes_ = ports.AddCounter("keyframes");
    c_landmarks_ = ports.AddCounter("landmarks");
    c_priors_ = ports.AddCounter("priors_added");
    c_gated_ = ports.AddCounter("priors_gated");
    c_unmatched_ = ports.AddCounter("priors_unmatched_time");
    c_fixed_ = ports.AddCounter("landmarks_fixed");
    c_budget_ = ports.AddCounter("time_budget_hits");
    c_failures_ = ports.AddCounter("solver_failures");
    c_bad_ = ports.AddCounter("bad_input");
    c_exceptions_ = ports.AddCounter("exceptions");
    c_resets_ = ports.AddCounter("resets");
    log_ = &ports.log();
    ports.SetPeriodic(p_.optimize_hz);
  }

  void Finish() override {
    if (p_.map_out.empty()) return;
    const EnrichSummary s = WriteEnrichedMap(p_.map_out, given_, p_.features_csv, kept_.Landmarks(), p_.enrich,
                                             projection_, p_.map_out_note);
    std::fprintf(stderr, "graph: map_out %s: %d given, %d matched, %d new (dropped %d wide, %d duplicate)\n",
                 p_.map_out.c_str(), s.given, s.matched, s.added, s.dropped_wide, s.dropped_duplicate);
  }

  StepStatus Step(const StepContext& ctx) noexcept override {
    try {
      return DoStep(ctx);
    } catch (...) {
      // The core counts its problems; anything escaping it is a bug, counted, never propagated.
      ++*c_exceptions_;
      return StepStatus::kError;
    }
  }

 private:
  StepStatus DoStep(const StepContext& ctx) {
    odo_.clear();
    mcl_.clear();
    tracks_.clear();
    events_.clear();
    while (vo_in_->Take()) {
      const vo_delta_t& m = vo_in_->msg();
      const OdometryIncrement o = OdometryFromMsg(m);
      events_.push_back({o.utime, 0, static_cast<int>(odo_.size())});
      odo_.push_back(o);
    }
    while (mcl_in_->Take()) {
      const pose_mcl_t& m = mcl_in_->msg();
      GlobalPoseInput g;
      g.utime = m.utime;
      g.T_map_body = SE2(m.x, m.y, m.heading_rad);
      g.cov = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(m.cov);
      g.valid = m.state == pose_mcl_t::STATE_OK && m.mode_weight >= p_.min_mode_weight;
      events_.push_back({g.utime, 1, static_cast<int>(mcl_.size())});
      mcl_.push_back(g);
    }
    while (tracks_in_->Take()) {
      const landmark_tracks_t& m = tracks_in_->msg();
      TracksInput t;
      t.utime = m.utime;
      for (int i = 0; i < m.num; ++i) {
        TrackObservation o;
        o.track_id = m.track_id[i];
        o.p_odom = Eigen::Vector2d(m.x[i], m.y[i]);
        o.cov << m.cov[i][0], m.cov[i][1], m.cov[i][1], m.cov[i][2];
        o.observed = std::isfinite(m.x_body[i]) && std::isfinite(m.y_body[i]);
        o.class_id = m.class_id[i];
        t.tracks.push_back(o);
      }
      events_.push_back({t.utime, 2, static_cast<int>(tracks_.size())});
      tracks_.push_back(std::move(t));
    }
    if (events_.empty() && !dirty_) return StepStatus::kIdle;
    // Feed the core in capture-time order, so a global pose finds its VO frame.
    std::stable_sort(events_.begin(), events_.end(), [](const Event& a, const Event& b) {
      return a.utime != b.utime ? a.utime < b.utime : a.kind < b.kind;
    });
    for (const Event& e : events_) {
      if (e.kind == 0) builder_->AddOdometry(odo_[e.index]);
      if (e.kind == 1) builder_->AddGlobalPose(mcl_[e.index]);
      if (e.kind == 2) builder_->AddTracks(tracks_[e.index]);
    }
    dirty_ = false;
    if (!builder_->started()) {
      Publish();
      return StepStatus::kIdle;
    }
    Stopwatch sw;
    summary_ = builder_->Optimize();
    solve_ms_ = static_cast<float>(sw.ElapsedMs());
    Publish();
    if (summary_.termination == Termination::kTimeBudget && ctx.lockstep == false) {
      log_->Warn(ctx.now_us, "graph: time budget hit after %g iterations (%g poses)", summary_.iterations,
                 summary_.num_poses);
    }
    return summary_.IsSolutionUsable() ? StepStatus::kOk : StepStatus::kDegraded;
  }

  void Publish() {
    const BuilderCounters& c = builder_->counters();
    *c_keyframes_ = c.keyframes;
    *c_landmarks_ = c.landmarks;
    *c_priors_ = c.priors_added;
    *c_gated_ = c.priors_gated;
    *c_unmatched_ = c.priors_unmatched_time;
    *c_fixed_ = c.landmarks_fixed;
    *c_budget_ = c.time_budget_hits;
    *c_failures_ = c.solver_failures;
    *c_bad_ = c.bad_input;
    *c_resets_ = c.resets;
    const SmoothedPose sp = builder_->Smoothed();
    if (!sp.valid) return;  // not yet in the map frame
    pose_smoothed_t& m = pose_out_->msg();
    m.utime = sp.utime;
    m.x = sp.T_map_body.x;
    m.y = sp.T_map_body.y;
    m.heading_rad = sp.T_map_body.theta;
    for (int i = 0; i < 9; ++i) m.cov[i] = sp.cov(i / 3, i % 3);
    m.num_poses = builder_->graph().num_poses();
    m.num_landmarks = builder_->graph().num_points();
    m.iterations = summary_.iterations;
    m.chi2 = summary_.chi2_final;
    m.solve_ms = solve_ms_;
    switch (summary_.termination) {
      case Termination::kConverged: m.termination = pose_smoothed_t::TERMINATION_CONVERGED; break;
      case Termination::kMaxIterations: m.termination = pose_smoothed_t::TERMINATION_MAX_ITERATIONS; break;
      case Termination::kTimeBudget: m.termination = pose_smoothed_t::TERMINATION_TIME_BUDGET; break;
      default: m.termination = pose_smoothed_t::TERMINATION_FAILED; break;
    }
    pose_out_->Publish();

    const auto& lms = builder_->Landmarks();
    if (!p_.map_out.empty()) kept_.Update(lms);  // grows with new landmarks only, as the graph does
    map_update_t& u = map_out_->msg();
    u.utime = sp.utime;
    u.num = static_cast<int32_t>(lms.size());
    u.feature_id.resize(lms.size());
    u.track_id.resize(lms.size());
    u.x.resize(lms.size());
    u.y.resize(lms.size());
    u.cov.resize(lms.size());
    u.class_id.resize(lms.size());
    for (size_t i = 0; i < lms.size(); ++i) {
      const LandmarkEstimate& l = lms[i];
      u.feature_id[i] = l.feature_id;
      u.track_id[i] = l.track_id;
      u.x[i] = l.p_map.x();
      u.y[i] = l.p_map.y();
      u.cov[i] = {static_cast<float>(l.cov(0, 0)), static_cast<float>(l.cov(0, 1)), static_cast<float>(l.cov(1, 1))};
      u.class_id[i] = l.class_id;
    }
    map_out_->Publish();
  }

  GraphNodeParams p_;
  std::unique_ptr<GraphBuilder> builder_;
  std::vector<MapFeature> given_;  // features_csv as loaded (map_out merges into it)
  map::Projection projection_;     // of osm, for map_out
  LandmarkAccumulator kept_;       // every landmark of the drive, across restarts (map_out)
  Input<vo_delta_t>* vo_in_ = nullptr;
  Input<pose_mcl_t>* mcl_in_ = nullptr;
  Input<landmark_tracks_t>* tracks_in_ = nullptr;
  Output<pose_smoothed_t>* pose_out_ = nullptr;
  Output<map_update_t>* map_out_ = nullptr;
  int64_t *c_keyframes_ = nullptr, *c_landmarks_ = nullptr, *c_priors_ = nullptr, *c_gated_ = nullptr,
          *c_unmatched_ = nullptr, *c_fixed_ = nullptr, *c_budget_ = nullptr, *c_failures_ = nullptr,
          *c_bad_ = nullptr, *c_exceptions_ = nullptr, *c_resets_ = nullptr;
  RtLog* log_ = nullptr;
  std::vector<OdometryIncrement> odo_;
  std::vector<GlobalPoseInput> mcl_;
  std::vector<TracksInput> tracks_;
  std::vector<Event> events_;
  bool dirty_ = false;
  Summary summary_;
  float solve_ms_ = 0.0f;
};

}  // namespace

void RegisterGraphNode() {
  RegisterModule("graph", "pose-graph back end (paper B): VO_DELTA, POSE_MCL, LANDMARK_TRACKS -> POSE_SMOOTHED, MAP_UPDATE",
                 [] { return std::make_unique<GraphNode>(); });
}

}  // namespace maploc::graph
