#include "view_state.hpp"

#include <algorithm>
#include <cmath>
#include <regex>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "maploc/common/se2.hpp"
#include "maploc/config_t.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/landmark_tracks_t.hpp"
#include "maploc/map_update_t.hpp"
#include "maploc/module_stats_t.hpp"
#include "maploc/particles_t.hpp"
#include "maploc/place_match_t.hpp"
#include "maploc/pose_mcl_t.hpp"
#include "maploc/pose_smoothed_t.hpp"

namespace maploc::view {

const char* const kViewChannelRegex =
    "POSE_MCL|POSE_SMOOTHED|PARTICLES|PLACE_MATCH|GROUND_TRUTH|LANDMARK_TRACKS|MAP_UPDATE|CONFIG|STATS_.*";

bool IsViewChannel(const std::string& c) {
  return c == "POSE_MCL" || c == "POSE_SMOOTHED" || c == "PARTICLES" || c == "PLACE_MATCH" || c == "GROUND_TRUTH" ||
         c == "LANDMARK_TRACKS" || c == "MAP_UPDATE" || c == "CONFIG" || c.rfind("STATS_", 0) == 0;
}

namespace {

enum TrailIndex { kTrailMcl = 0, kTrailSmoothed = 1, kTrailTruth = 2 };
const char* const kTrailNames[3] = {"mcl", "smoothed", "truth"};

template <class Msg>
bool Decode(const uint8_t* data, size_t size, Msg* m) {
  const int n = m->decode(data, 0, static_cast<int>(size));
  return n >= 0 && static_cast<size_t>(n) == size;
}

// JSON has no NaN or infinity: those become null.
void Num(std::string* out, double v, int decimals) {
  if (!std::isfinite(v)) {
    *out += "null";
    return;
  }
  fmt::format_to(std::back_inserter(*out), "{:.{}f}", v, decimals);
}

void JsonString(std::string* out, const std::string& s) {
  *out += '"';
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      *out += '\\';
      *out += ch;
    } else if (c < 0x20 || c >= 0x7f) {
      fmt::format_to(std::back_inserter(*out), "\\u{:04x}", c);  // keeps the frame ASCII
    } else {
      *out += ch;
    }
  }
  *out += '"';
}

void PoseJson(std::string* out, const char* name, const DrawPose& p) {
  fmt::format_to(std::back_inserter(*out), "\"{}\":", name);
  if (!p.valid) {
    *out += "null,";
    return;
  }
  fmt::format_to(std::back_inserter(*out), "{{\"seq\":{},\"utime\":{},\"x\":", p.seq, p.utime);
  Num(out, p.x, 2);
  *out += ",\"y\":";
  Num(out, p.y, 2);
  *out += ",\"h\":";
  Num(out, p.heading_rad, 4);
  *out += ",\"cov\":[";
  Num(out, p.cxx, 4);
  *out += ',';
  Num(out, p.cxy, 4);
  *out += ',';
  Num(out, p.cyy, 4);
  fmt::format_to(std::back_inserter(*out), "],\"state\":{},\"on_road\":{},\"ess\":", p.state, p.on_road);
  Num(out, p.ess, 1);
  fmt::format_to(std::back_inserter(*out), ",\"n\":{}}},", p.num_particles);
}

void FloatArray(std::string* out, const float* v, size_t n, int decimals) {
  *out += '[';
  for (size_t i = 0; i < n; ++i) {
    if (i > 0) *out += ',';
    Num(out, v[i], decimals);
  }
  *out += ']';
}

}  // namespace

void Trail::Add(double x, double y, double min_step_m, int max_points) {
  if (!std::isfinite(x) || !std::isfinite(y)) return;
  const size_t n = xy.size();
  if (n >= 2 && std::hypot(x - xy[n - 2], y - xy[n - 1]) < min_step_m) return;
  if (static_cast<int>(n / 2) >= max_points) {  // thin by 2: the drawn shape keeps its extent
    size_t w = 0;
    for (size_t i = 0; i < n; i += 4, w += 2) xy[w] = xy[i], xy[w + 1] = xy[i + 1];
    xy.resize(w);
    ++generation;
  }
  xy.push_back(static_cast<float>(x));
  xy.push_back(static_cast<float>(y));
}

void Trail::Clear() {
  xy.clear();
  ++generation;
}

ViewState::ViewState(const ViewParams& params) : p_(params) {
  p_.max_particles = std::max(1, p_.max_particles);
  p_.max_trail_points = std::max(2, p_.max_trail_points);
  p_.max_place_matches = std::max(1, p_.max_place_matches);
}

void ViewState::Clear() {
  const std::string osm = config_osm_;
  const ViewParams p = p_;
  std::array<int, 3> gen{};
  for (size_t i = 0; i < 3; ++i) gen[i] = trails_[i].generation;
  *this = ViewState(p);
  for (size_t i = 0; i < 3; ++i) trails_[i].generation = gen[i] + 1;
  config_osm_ = osm;  // the map stays the same over a seek
}

bool ViewState::Observe(const std::string& channel, const uint8_t* data, size_t size, int64_t t_us) {
  const int64_t undecodable_before = counts_.undecodable;
  if (channel == "POSE_MCL") {
    pose_mcl_t m;
    if (!Decode(data, size, &m)) return ++counts_.undecodable, false;
    mcl_ = DrawPose{true, m.utime, m.seq, m.x, m.y, m.heading_rad, m.cov[0], m.cov[1], m.cov[4],
                    m.state, m.on_road != 0, m.ess, m.num_particles};
    ++counts_.pose_mcl;
    if (m.state != pose_mcl_t::STATE_NOT_INITIALIZED)
      trails_[kTrailMcl].Add(m.x, m.y, p_.trail_min_step_m, p_.max_trail_points);
  } else if (channel == "POSE_SMOOTHED") {
    pose_smoothed_t m;
    if (!Decode(data, size, &m)) return ++counts_.undecodable, false;
    smoothed_ = DrawPose{true, m.utime, m.seq, m.x, m.y, m.heading_rad, m.cov[0], m.cov[1], m.cov[4], -1, false, 0, 0};
    ++counts_.pose_smoothed;
    trails_[kTrailSmoothed].Add(m.x, m.y, p_.trail_min_step_m, p_.max_trail_points);
  } else if (channel == "GROUND_TRUTH") {
    ground_truth_t m;
    if (!Decode(data, size, &m)) return ++counts_.undecodable, false;
    ++counts_.ground_truth;
    if (!m.has_map_pose) return true;  // a KITTI pose without the map alignment: nothing to draw
    truth_ = DrawPose{true, m.utime, m.seq, m.x, m.y, m.heading_rad, 0, 0, 0, -1, false, 0, 0};
    trails_[kTrailTruth].Add(m.x, m.y, p_.trail_min_step_m, p_.max_trail_points);
  } else if (channel == "PARTICLES") {
    particles_t m;
    if (!Decode(data, size, &m)) return ++counts_.undecodable, false;
    ++counts_.particles;
    particles_total_ = m.total;
    const int stride = std::max(1, (m.num + p_.max_particles - 1) / p_.max_particles);
    particles_x_.clear(), particles_y_.clear(), particles_w_.clear();
    for (int i = 0; i < m.num; i += stride) {
      particles_x_.push_back(m.x[i]);
      particles_y_.push_back(m.y[i]);
      particles_w_.push_back(m.weight[i]);
    }
  } else if (channel == "PLACE_MATCH") {
    place_match_t m;
    if (!Decode(data, size, &m)) return ++counts_.undecodable, false;
    ++counts_.place_match;
    if (m.node_id < 0) return true;  // no match to draw
    places_.push_back(Place{static_cast<float>(m.x), static_cast<float>(m.y), m.confidence, m.probability,
                            m.confident != 0, t_us});
    while (static_cast<int>(places_.size()) > p_.max_place_matches) places_.pop_front();
  } else if (channel == "LANDMARK_TRACKS") {
    landmark_tracks_t m;
    if (!Decode(data, size, &m)) return ++counts_.undecodable, false;
    ++counts_.landmark_tracks;
    // Tracks are in the odometry frame; the filter's newest pose places the odometry frame on the
    // map: T_map_odom = T_map_body (POSE_MCL) * T_odom_body^-1 (the tracks' own vehicle pose).
    landmarks_.clear();
    if (!mcl_.valid) return true;
    const SE2 T_map_odom = SE2(mcl_.x, mcl_.y, mcl_.heading_rad) * SE2(m.odom_x, m.odom_y, m.odom_heading).Inverse();
    const double c = std::cos(T_map_odom.theta), s = std::sin(T_map_odom.theta);
    for (int i = 0; i < m.num; ++i) {
      const Eigen::Vector2d p = T_map_odom * Eigen::Vector2d(m.x[i], m.y[i]);
      // R C R^T of the (xx, xy, yy) covariance.
      const double a = m.cov[i][0], b = m.cov[i][1], d = m.cov[i][2];
      const double xx = c * c * a - 2 * c * s * b + s * s * d, yy = s * s * a + 2 * c * s * b + c * c * d,
                   xy = c * s * (a - d) + (c * c - s * s) * b;
      landmarks_.push_back(DrawPoint{static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(xx),
                                  static_cast<float>(xy), static_cast<float>(yy), m.track_id[i]});
    }
  } else if (channel == "MAP_UPDATE") {
    map_update_t m;
    if (!Decode(data, size, &m)) return ++counts_.undecodable, false;
    ++counts_.map_update;
    features_.clear();
    for (int i = 0; i < m.num; ++i)
      features_.push_back(DrawPoint{static_cast<float>(m.x[i]), static_cast<float>(m.y[i]), m.cov[i][0], m.cov[i][1],
                                 m.cov[i][2], m.feature_id[i]});
  } else if (channel == "CONFIG") {
    ObserveConfig(data, size);
  } else if (channel.rfind("STATS_", 0) == 0) {
    ObserveStats(data, size, t_us);
  } else {
    return false;
  }
  return counts_.undecodable == undecodable_before;
}

void ViewState::ObserveStats(const uint8_t* data, size_t size, int64_t t_us) {
  module_stats_t m;
  if (!Decode(data, size, &m)) {
    ++counts_.undecodable;
    return;
  }
  ++counts_.stats;
  ModuleHealth& h = health_[m.module];
  h.module = m.module;
  h.report_t_us = t_us;
  h.steps = m.steps;
  h.deadline_misses = m.deadline_misses;
  h.period_ms = m.period_ms;
  h.step_p50_ms = m.step_p50_ms;
  h.step_p99_ms = m.step_p99_ms;
  h.step_max_ms = m.step_max_ms;
  h.latency_p99_ms = m.latency_p99_ms;
  h.drops = h.seq_gaps = h.decode_errors = 0;
  h.max_input_age_ms = 0;
  h.stale_inputs.clear();
  for (const auto& in : m.inputs) {
    h.drops += in.dropped;
    h.seq_gaps += in.seq_gaps;
    h.decode_errors += in.decode_errors;
    h.max_input_age_ms = std::max(h.max_input_age_ms, in.age_ms);
    if (in.received > 0 && in.age_ms > p_.stale_input_ms) {
      if (!h.stale_inputs.empty()) h.stale_inputs += ", ";
      h.stale_inputs += fmt::format("{} ({:.0f} ms)", in.channel, in.age_ms);
    }
  }
}

void ViewState::ObserveConfig(const uint8_t* data, size_t size) {
  config_t m;
  if (!Decode(data, size, &m)) {
    ++counts_.undecodable;
    return;
  }
  try {
    const YAML::Node root = YAML::Load(m.yaml);
    const YAML::Node osm = root["modules"]["mcl"]["osm"];
    if (osm && osm.IsScalar()) config_osm_ = osm.as<std::string>();
  } catch (const std::exception&) {
    ++counts_.undecodable;  // a CONFIG we cannot read only costs the automatic map
  }
}

std::string ViewState::Frame(TrailCursor* cursor, int64_t now_us, const std::string& extra) const {
  std::string out;
  out.reserve(16384);
  out += '{';
  if (!extra.empty()) out += extra + ",";
  fmt::format_to(std::back_inserter(out),
                 "\"counts\":{{\"pose_mcl\":{},\"pose_smoothed\":{},\"particles\":{},\"place_match\":{},"
                 "\"ground_truth\":{},\"landmark_tracks\":{},\"map_update\":{},\"stats\":{},\"undecodable\":{}}},",
                 counts_.pose_mcl, counts_.pose_smoothed, counts_.particles, counts_.place_match,
                 counts_.ground_truth, counts_.landmark_tracks, counts_.map_update, counts_.stats,
                 counts_.undecodable);
  PoseJson(&out, "mcl", mcl_);
  PoseJson(&out, "smoothed", smoothed_);
  PoseJson(&out, "truth", truth_);
  fmt::format_to(std::back_inserter(out), "\"particles\":{{\"total\":{},\"x\":", particles_total_);
  FloatArray(&out, particles_x_.data(), particles_x_.size(), 2);
  out += ",\"y\":";
  FloatArray(&out, particles_y_.data(), particles_y_.size(), 2);
  out += ",\"w\":";
  FloatArray(&out, particles_w_.data(), particles_w_.size(), 6);
  out += "},\"places\":[";
  for (size_t i = 0; i < places_.size(); ++i) {
    const Place& p = places_[i];
    if (i > 0) out += ',';
    out += '[';
    Num(&out, p.x, 2), out += ',', Num(&out, p.y, 2), out += ',', Num(&out, p.confidence, 3), out += ',';
    Num(&out, p.probability, 3);
    fmt::format_to(std::back_inserter(out), ",{},{}]", p.confident ? 1 : 0, p.t_us);
  }
  out += "],";
  for (const auto& [name, pts] : {std::pair<const char*, const std::vector<DrawPoint>*>{"landmarks", &landmarks_},
                                  std::pair<const char*, const std::vector<DrawPoint>*>{"features", &features_}}) {
    fmt::format_to(std::back_inserter(out), "\"{}\":[", name);
    for (size_t i = 0; i < pts->size(); ++i) {
      const DrawPoint& q = (*pts)[i];
      if (i > 0) out += ',';
      out += '[';
      Num(&out, q.x, 2), out += ',', Num(&out, q.y, 2), out += ',', Num(&out, q.cxx, 4), out += ',';
      Num(&out, q.cxy, 4), out += ',', Num(&out, q.cyy, 4);
      fmt::format_to(std::back_inserter(out), ",{}]", q.id);
    }
    out += "],";
  }
  // Trails: the points this page has not had; "reset" when it must drop what it has.
  out += "\"trails\":{";
  for (size_t i = 0; i < 3; ++i) {
    const Trail& t = trails_[i];
    const bool reset = cursor->generation[i] != t.generation || cursor->sent[i] > t.xy.size();
    if (reset) cursor->sent[i] = 0;
    fmt::format_to(std::back_inserter(out), "{}\"{}\":{{\"reset\":{},\"xy\":", i > 0 ? "," : "", kTrailNames[i],
                   reset);
    FloatArray(&out, t.xy.data() + cursor->sent[i], t.xy.size() - cursor->sent[i], 2);
    out += '}';
    cursor->generation[i] = t.generation;
    cursor->sent[i] = t.xy.size();
  }
  out += "},\"health\":[";
  bool first = true;
  for (const auto& [name, h] : health_) {
    if (!first) out += ',';
    first = false;
    const double since_s = (now_us - h.report_t_us) * 1e-6;
    out += "{\"module\":";
    JsonString(&out, h.module);
    fmt::format_to(std::back_inserter(out),
                   ",\"steps\":{},\"misses\":{},\"drops\":{},\"gaps\":{},\"undecodable\":{},\"period_ms\":{:.1f},"
                   "\"step_p50_ms\":{:.3f},\"step_p99_ms\":{:.3f},\"step_max_ms\":{:.3f},\"latency_p99_ms\":{:.3f},"
                   "\"max_input_age_ms\":{:.1f},\"since_report_s\":{:.1f},\"silent\":{},\"stale\":",
                   h.steps, h.deadline_misses, h.drops, h.seq_gaps, h.decode_errors, h.period_ms, h.step_p50_ms,
                   h.step_p99_ms, h.step_max_ms, h.latency_p99_ms, h.max_input_age_ms, since_s,
                   since_s > p_.stats_timeout_s);
    JsonString(&out, h.stale_inputs);
    out += '}';
  }
  out += "]}";
  return out;
}

}  // namespace maploc::view
