#include "landmarks_node.hpp"
#include "obs_convert.hpp"

#include <cmath>
#include <limits>

#include "maploc/common/error.hpp"
#include "maploc/common/odometry_msg.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/runtime/registry.hpp"

namespace maploc::landmarks {

using runtime::ConfigNode;
using RtStatus = runtime::StepStatus;

NodeParams ReadNodeParams(const ConfigNode& cfg) {
  NodeParams p;
  runtime::ReadParams(cfg, &p);  // ranges are checked (file:line) as the keys are read
  // The cross-field conditions; their messages start with the field's name.
  std::string why;
  const ConfigNode tc = cfg.Child("tracker");
  if (!p.tracker.Validate(&why)) throw Error(tc.Where(why.substr(0, why.find(' '))) + ": " + why);
  const ConfigNode oc = cfg.Child("odometry");
  if (!p.odometry.Validate(&why)) throw Error(oc.Where(why.substr(0, why.find(' '))) + ": " + why);
  return p;
}

void LandmarksNode::Configure(const ConfigNode& cfg) {
  p_ = ReadNodeParams(cfg);
  tracker_ = std::make_unique<Tracker>(p_.tracker);
  odometry_ = std::make_unique<OdometryBuffer>(p_.odometry);
  pending_.resize(static_cast<size_t>(p_.obs_queue));
  for (Pending& q : pending_) q.obs.detections.reserve(static_cast<size_t>(p_.tracker.max_detections));
}

void LandmarksNode::Connect(runtime::Ports& ports) {
  using runtime::InputPolicy;
  obs_in_ = ports.AddInput<landmark_obs_t>(p_.obs_channel, InputPolicy::Fifo(p_.obs_queue));
  vo_in_ = ports.AddInput<vo_delta_t>(p_.vo_channel, InputPolicy::Fifo(p_.vo_queue));
  out_ = ports.AddOutput<landmark_tracks_t>(p_.output_channel);
  ports.SetEventDriven();
  c_scans_ = ports.AddCounter("scans");
  c_no_pose_ = ports.AddCounter("scans_no_pose");
  c_obs_overflow_ = ports.AddCounter("obs_forced");
  c_obs_bad_ = ports.AddCounter("obs_malformed");
  c_vo_rejected_ = ports.AddCounter("vo_rejected");
  c_vo_mono_ = ports.AddCounter("vo_mono");
  c_invalid_det_ = ports.AddCounter("detections_invalid");
  c_bad_class_ = ports.AddCounter("detections_bad_class");
  c_cov_defaulted_ = ports.AddCounter("detections_cov_defaulted");
  c_births_ = ports.AddCounter("births");
  c_confirmations_ = ports.AddCounter("confirmations");
  c_deleted_ = ports.AddCounter("deletions");
  c_tracks_ = ports.AddCounter("tracks_now");
  c_confirmed_ = ports.AddCounter("confirmed_now");
}

void LandmarksNode::TakeVo() {
  while (vo_in_->Take()) {
    const vo_delta_t& m = vo_in_->msg();
    if (m.kind == vo_delta_t::KIND_MONO) ++*c_vo_mono_;  // raw units: used as is, counted
    if (!odometry_->Add(OdometryFromMsg(m))) ++*c_vo_rejected_;
  }
}

void LandmarksNode::TakeObs() {
  while (obs_in_->Take()) {
    const landmark_obs_t& m = obs_in_->msg();
    const size_t n = static_cast<size_t>(std::max(0, m.num));
    if (m.num < 0 || m.x.size() != n || m.y.size() != n || m.cov.size() != n || m.class_id.size() != n ||
        m.width.size() != n || m.height.size() != n) {
      ++*c_obs_bad_;
      continue;
    }
    if (pending_size_ == static_cast<int>(pending_.size())) {
      // Queue full: the oldest stops waiting for its VO.
      ++*c_obs_overflow_;
      Process(pending_[pending_head_].obs);
      pending_head_ = (pending_head_ + 1) % static_cast<int>(pending_.size());
      --pending_size_;
    }
    ObservationSet& o = pending_[(pending_head_ + pending_size_) % pending_.size()].obs;
    ++pending_size_;
    o.utime = m.utime;
    o.detections.resize(n);  // within the reserved capacity unless a scan exceeds max_detections
    for (size_t i = 0; i < n; ++i) o.detections[i] = DetectionFromObs(m, static_cast<int>(i));
  }
}

bool LandmarksNode::Ready(const ObservationSet& obs, int64_t now_us) const {
  return (!odometry_->empty() && odometry_->newest_utime() >= obs.utime) || now_us - obs.utime > p_.max_wait_us;
}

RtStatus LandmarksNode::Process(const ObservationSet& obs) {
  ++*c_scans_;
  MotionInput motion;
  if (!odometry_->MotionAt(obs.utime, &motion)) {
    ++*c_no_pose_;
    return RtStatus::kError;
  }
  const StepReport& r = tracker_->Step(obs, motion);
  if (r.status != StepStatus::kOk) return RtStatus::kError;
  Publish(obs, motion);
  return r.num_valid == r.num_detections ? RtStatus::kOk : RtStatus::kDegraded;
}

void LandmarksNode::Publish(const ObservationSet& obs, const MotionInput& motion) {
  landmark_tracks_t& m = out_->msg();
  m.utime = obs.utime;
  m.odom_x = motion.T_odom_body.x;
  m.odom_y = motion.T_odom_body.y;
  m.odom_heading = motion.T_odom_body.theta;
  // The arrays only grow (encode reads the first `num` entries), so that publishing does not
  // allocate once the largest track set has been seen; cov's inner vectors are reused.
  size_t n = 0;
  for (const Track& t : tracker_->tracks()) n += t.confirmed ? 1 : 0;
  if (m.track_id.size() < n) {
    m.track_id.resize(n);
    m.x.resize(n);
    m.y.resize(n);
    m.cov.resize(n, std::vector<float>(3, 0.0f));
    m.x_body.resize(n);
    m.y_body.resize(n);
    m.existence.resize(n);
    m.class_id.resize(n);
    m.width.resize(n);
    m.hits.resize(n);
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  size_t i = 0;
  for (const Track& t : tracker_->tracks()) {
    if (!t.confirmed) continue;
    m.track_id[i] = t.id;
    m.x[i] = t.p_odom.x();
    m.y[i] = t.p_odom.y();
    m.cov[i][0] = static_cast<float>(t.cov_odom(0, 0));
    m.cov[i][1] = static_cast<float>(t.cov_odom(0, 1));
    m.cov[i][2] = static_cast<float>(t.cov_odom(1, 1));
    m.x_body[i] = t.observed ? static_cast<float>(t.z_body_last.x()) : nan;
    m.y_body[i] = t.observed ? static_cast<float>(t.z_body_last.y()) : nan;
    m.existence[i] = static_cast<float>(t.existence);
    m.class_id[i] = static_cast<int8_t>(t.class_id);
    m.width[i] = static_cast<float>(t.WidthM());
    m.hits[i] = t.hits;
    ++i;
  }
  m.num = static_cast<int32_t>(n);
  if (m.num > 0 || p_.publish_empty) out_->Publish();
}

void LandmarksNode::UpdateCounters() {
  const TrackerCounters& c = tracker_->counters();
  *c_invalid_det_ = c.invalid_detections;
  *c_bad_class_ = c.bad_class;
  *c_cov_defaulted_ = c.cov_defaulted;
  *c_births_ = c.births;
  *c_confirmations_ = c.confirmations;
  *c_deleted_ = c.deleted_tentative + c.deleted_misses + c.deleted_existence + c.deleted_range;
  *c_tracks_ = tracker_->last_report().num_tracks;
  *c_confirmed_ = tracker_->last_report().num_confirmed;
}

RtStatus LandmarksNode::Step(const runtime::StepContext& ctx) noexcept {
  TakeVo();
  TakeObs();
  RtStatus status = RtStatus::kIdle;
  while (pending_size_ > 0 && Ready(pending_[pending_head_].obs, ctx.now_us)) {
    const RtStatus s = Process(pending_[pending_head_].obs);
    pending_head_ = (pending_head_ + 1) % static_cast<int>(pending_.size());
    --pending_size_;
    if (status == RtStatus::kIdle || static_cast<int>(s) > static_cast<int>(status)) status = s;
  }
  UpdateCounters();
  return status;
}

void RegisterLandmarksModule() {
  runtime::RegisterModule("landmarks", "landmark tracker: LANDMARK_OBS + VO_DELTA -> LANDMARK_TRACKS",
                          [] { return std::make_unique<LandmarksNode>(); });
}

}  // namespace maploc::landmarks
