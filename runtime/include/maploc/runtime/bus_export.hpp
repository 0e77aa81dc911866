#pragma once
// Bus export: chosen channels of the in-process bus (memq://) re-published on another LCM URL
// (udpm://...?ttl=0), so `maploc top`, lcm-spy and lcm-logger in another process see a chain
// that runs on memq:// without putting its images on the network.
//
// The bus thread only copies a matching message into a bounded queue of preallocated slots
// (a mutex held for a memcpy) and returns; the export thread owns its own LCM instance and
// publishes from the queue. A full queue drops the incoming message and counts it: the modules
// are never delayed by the export. Config (`bus: export:`; strict):
//   url:      ""            LCM URL to export to; empty = no export
//   channels: [STATS_.*, POSE_.*, PLACE_MATCH]   LCM channel regexes (full match)
//   decimate: {PARTICLES: 5}  export every N-th message of a channel (the channel is exported
//                             even when no regex names it)
//   queue:    256           slots between the bus thread and the export thread [messages]
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "maploc/runtime/config.hpp"

namespace maploc::runtime {

class Bus;

struct BusExportParams {
  std::string url;
  std::vector<std::string> channels = {"STATS_.*", "POSE_.*", "PLACE_MATCH"};
  std::map<std::string, int> decimate;  // channel -> every N-th message [-]
  int queue = 256;
  /// Reads `bus.export`; throws maploc::Error naming the key for a bad value.
  static BusExportParams Read(const ConfigNode& export_cfg, const std::string& bus_url);
  bool enabled() const { return !url.empty(); }
};

struct BusExportCounts {
  int64_t matched = 0;     // messages of exported channels seen on the bus
  int64_t decimated = 0;   // skipped by `decimate`
  int64_t exported = 0;    // published on the export URL
  int64_t dropped = 0;     // rejected because the queue was full
  int64_t errors = 0;      // publish failures on the export URL
};

class BusExport {
 public:
  /// Opens the export URL (throws maploc::Error naming it when it cannot be opened).
  explicit BusExport(const BusExportParams& p);
  ~BusExport();
  /// Subscribes on `bus` (call before the bus thread starts) and starts the export thread.
  void Start(Bus* bus);
  /// Publishes what is queued, then stops the thread (call after the bus thread has stopped).
  void Stop();
  BusExportCounts counts() const;
  /// One line for the run summary.
  std::string Summary() const;
  const BusExportParams& params() const { return p_; }

 private:
  struct Slot {
    std::string channel;
    std::vector<uint8_t> bytes;
    size_t size = 0;
  };
  /// Bus thread: decimation and the copy into a free slot.
  void OnMessage(const std::string& channel, const uint8_t* data, size_t size);
  void Loop();

  BusExportParams p_;
  std::unique_ptr<Bus> out_;
  std::regex match_;
  std::map<std::string, int64_t> decimate_seen_;  // bus thread only; keys fixed at construction
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Slot> slots_;
  size_t head_ = 0, count_ = 0;
  bool stop_ = false;
  std::thread thread_;
  std::atomic<int64_t> matched_{0}, decimated_{0}, exported_{0}, dropped_{0}, errors_{0};
};

}  // namespace maploc::runtime
