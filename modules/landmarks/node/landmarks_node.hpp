#pragma once
// The `landmarks` node: LANDMARK_OBS + VO_DELTA -> LANDMARK_TRACKS, event-driven.
//
// VO deltas go into an OdometryBuffer; each observation set waits (bounded, in clock time) until
// the VO covering its capture time has arrived, then gets its pose and relative-motion covariance
// and is stepped through the Tracker; the confirmed tracks are published with the observation's
// utime. Bad messages are counted (STATS_LANDMARKS), never thrown.
#include <cstdint>
#include <string>
#include <vector>

#include "maploc/landmark_obs_t.hpp"
#include "maploc/landmark_tracks_t.hpp"
#include "maploc/landmarks/odometry_buffer.hpp"
#include "maploc/landmarks/tracker.hpp"
#include "maploc/runtime/module.hpp"
#include "maploc/vo_delta_t.hpp"

namespace maploc::landmarks {

struct NodeParams {
  std::string obs_channel = "LANDMARK_OBS";
  std::string vo_channel = "VO_DELTA";
  std::string output_channel = "LANDMARK_TRACKS";
  int obs_queue = 8;                 // observation sets waiting for their VO (fifo) [-]
  int vo_queue = 64;                 // VO messages between steps (fifo: every delta counts) [-]
  int64_t max_wait_us = 200000;      // an observation older than this (clock time) stops waiting
                                     // for VO and uses what is there [us]
  bool publish_empty = true;         // publish a message even when no track is confirmed
  TrackerParams tracker;
  OdometryParams odometry;

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("obs_channel", &obs_channel, "-", "LANDMARK_OBS input");
    a->Visit("vo_channel", &vo_channel, "-", "VO_DELTA input");
    a->Visit("output_channel", &output_channel, "-", "LANDMARK_TRACKS output");
    a->Visit("obs_queue", &obs_queue, "-", "observation sets waiting for their VO (fifo)", Between(1, 1024));
    a->Visit("vo_queue", &vo_queue, "-", "VO messages between steps (fifo)", Between(1, 100000));
    a->Visit("max_wait_us", &max_wait_us, "us", "an observation older than this stops waiting for VO", NonNegative());
    a->Visit("publish_empty", &publish_empty, "-", "publish even when no track is confirmed");
    a->VisitStruct("tracker", &tracker, "the multi-target tracker");
    a->VisitStruct("odometry", &odometry, "the VO buffer giving each scan its pose and motion");
  }
};

/// Reads the node's section: its own keys, `tracker: {...}` (TrackerParams) and
/// `odometry: {...}` (OdometryParams), every field under its own name. Throws maploc::Error
/// naming the file and the key for a bad value.
NodeParams ReadNodeParams(const runtime::ConfigNode& cfg);

class LandmarksNode : public runtime::Module {
 public:
  void Configure(const runtime::ConfigNode& cfg) override;
  void Connect(runtime::Ports& ports) override;
  runtime::StepStatus Step(const runtime::StepContext& ctx) noexcept override;

 private:
  struct Pending {
    ObservationSet obs;
    bool used = false;
  };
  void TakeVo();
  void TakeObs();
  bool Ready(const ObservationSet& obs, int64_t now_us) const;
  runtime::StepStatus Process(const ObservationSet& obs);
  void Publish(const ObservationSet& obs, const MotionInput& motion);
  void UpdateCounters();

  NodeParams p_;
  std::unique_ptr<Tracker> tracker_;
  std::unique_ptr<OdometryBuffer> odometry_;
  runtime::Input<landmark_obs_t>* obs_in_ = nullptr;
  runtime::Input<vo_delta_t>* vo_in_ = nullptr;
  runtime::Output<landmark_tracks_t>* out_ = nullptr;
  std::vector<Pending> pending_;  // ring of obs_queue entries
  int pending_head_ = 0, pending_size_ = 0;
  // Counters in STATS_LANDMARKS (cumulative).
  int64_t* c_scans_ = nullptr;
  int64_t* c_no_pose_ = nullptr;
  int64_t* c_obs_overflow_ = nullptr;
  int64_t* c_obs_bad_ = nullptr;
  int64_t* c_vo_rejected_ = nullptr;
  int64_t* c_vo_mono_ = nullptr;
  int64_t* c_invalid_det_ = nullptr;
  int64_t* c_bad_class_ = nullptr;
  int64_t* c_cov_defaulted_ = nullptr;
  int64_t* c_births_ = nullptr;
  int64_t* c_confirmations_ = nullptr;
  int64_t* c_deleted_ = nullptr;
  int64_t* c_tracks_ = nullptr;
  int64_t* c_confirmed_ = nullptr;
};

void RegisterLandmarksModule();

}  // namespace maploc::landmarks
