#pragma once
// What `maploc view` draws, accumulated from the bus messages (live or from a log) and written as
// JSON frames for the page. No threads, no I/O: the caller feeds raw LCM messages in order and
// serialises access (the server holds one mutex around Observe / Frame).
//
// Bounded by construction, whatever the log's length or the filter's particle count:
//  - the particle cloud is the newest PARTICLES message decimated by a fixed stride to at most
//    ViewParams::max_particles points;
//  - each trail (POSE_MCL, POSE_SMOOTHED, GROUND_TRUTH) keeps a point only after the vehicle moved
//    trail_min_step_m, and when it reaches max_trail_points it drops every second point (the
//    trail's generation changes, so pages fetch it again);
//  - PLACE_MATCH keeps the newest max_place_matches matches; landmarks and map features are the
//    newest message of their channel.
// A page receives a trail incrementally: its TrailCursor remembers what it was sent.
#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <string>
#include <vector>

namespace maploc::view {

struct ViewParams {
  int max_particles = 600;         // particles drawn per frame [-]
  int max_trail_points = 20000;    // points per trail before it is thinned by 2 [-]
  double trail_min_step_m = 0.25;  // trail spacing [m]
  int max_place_matches = 200;     // newest place matches drawn [-]
  double stale_input_ms = 1000.0;  // an input older than this is flagged stale in the panel [ms]
  double stats_timeout_s = 3.0;    // a module without STATS for this long is flagged silent [s]
};

/// A planar pose with its (x, y) covariance, as drawn.
struct DrawPose {
  bool valid = false;
  int64_t utime = 0;
  int32_t seq = 0;
  double x = 0, y = 0, heading_rad = 0;
  double cxx = 0, cxy = 0, cyy = 0;  // [m^2]
  int state = -1;                    // pose_mcl_t::STATE_* (-1: not a filter pose)
  bool on_road = false;
  float ess = 0;
  int num_particles = 0;
};

/// A map-frame point with its (x, y) covariance: a landmark (id = track) or a feature (id = feature).
struct DrawPoint {
  float x, y, cxx, cxy, cyy;  // [m], [m^2]
  int id;
};

struct Trail {
  std::vector<float> xy;  // x0, y0, x1, y1, ... [m]
  int generation = 0;     // changes when points were dropped (a page must fetch it again)
  void Add(double x, double y, double min_step_m, int max_points);
  void Clear();
};

/// What one page has already received of each trail.
struct TrailCursor {
  std::array<int, 3> generation{{-1, -1, -1}};
  std::array<size_t, 3> sent{{0, 0, 0}};
};

struct ModuleHealth {
  std::string module;
  int64_t report_t_us = 0;  // bus/log time of the newest report
  int64_t steps = 0, deadline_misses = 0, drops = 0, seq_gaps = 0, decode_errors = 0;
  float period_ms = 0, step_p50_ms = 0, step_p99_ms = 0, step_max_ms = 0, latency_p99_ms = 0;
  float max_input_age_ms = 0;
  std::string stale_inputs;  // "CH (age ms), ..." of inputs older than stale_input_ms
};

struct ViewCounts {
  int64_t pose_mcl = 0, pose_smoothed = 0, particles = 0, place_match = 0, ground_truth = 0, landmark_tracks = 0,
          map_update = 0, stats = 0, undecodable = 0;
};

/// Channels the view decodes (a regex for LCM subscriptions and a predicate for logs).
extern const char* const kViewChannelRegex;
bool IsViewChannel(const std::string& channel);

class ViewState {
 public:
  explicit ViewState(const ViewParams& params = ViewParams());

  /// One raw LCM message; t_us = its bus receive time or log timestamp [us]. Returns false for a
  /// channel the view does not draw or bytes that do not decode (counted in counts().undecodable).
  bool Observe(const std::string& channel, const uint8_t* data, size_t size, int64_t t_us);
  /// Back to nothing (a seek in a log replays from its start).
  void Clear();

  /// One JSON object for the page: poses, particles, place matches, landmarks, features, the trail
  /// points `cursor` has not had yet (cursor updated), module health. `extra` is inserted verbatim
  /// as further members (e.g. the player's `"t_us":...,"playing":...`), "" for none.
  std::string Frame(TrailCursor* cursor, int64_t now_us, const std::string& extra) const;

  const ViewCounts& counts() const { return counts_; }
  const DrawPose& mcl() const { return mcl_; }
  const DrawPose& smoothed() const { return smoothed_; }
  const DrawPose& truth() const { return truth_; }
  const Trail& trail(int i) const { return trails_[static_cast<size_t>(i)]; }
  size_t num_particles_drawn() const { return particles_x_.size(); }
  int particles_total() const { return particles_total_; }
  size_t num_place_matches() const { return places_.size(); }
  const std::vector<DrawPoint>& landmarks() const { return landmarks_; }
  const std::vector<DrawPoint>& features() const { return features_; }
  const std::map<std::string, ModuleHealth>& health() const { return health_; }
  /// The OSM path of the filter in the newest CONFIG message ("" if none): modules.mcl.osm.
  const std::string& config_osm() const { return config_osm_; }

 private:
  struct Place {
    float x, y, confidence, probability;
    bool confident;
    int64_t t_us;
  };
  void ObserveStats(const uint8_t* data, size_t size, int64_t t_us);
  void ObserveConfig(const uint8_t* data, size_t size);

  ViewParams p_;
  ViewCounts counts_;
  DrawPose mcl_, smoothed_, truth_;
  std::array<Trail, 3> trails_;  // mcl, smoothed, truth
  std::vector<float> particles_x_, particles_y_, particles_w_;
  int particles_total_ = 0;
  std::deque<Place> places_;
  std::vector<DrawPoint> landmarks_, features_;
  std::map<std::string, ModuleHealth> health_;
  std::string config_osm_;
};

}  // namespace maploc::view
