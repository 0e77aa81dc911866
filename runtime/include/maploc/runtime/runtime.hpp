#pragma once
// The runtime: builds the modules named in a config, wires them to the bus and runs them in one
// of the three modes of DESIGN §5:
//   live      one thread per module (periodic on absolute deadlines or event-driven), a bus
//             thread, a logging thread; wall clock; bus URL from `bus.url`
//   replay    as live, plus a thread playing a log into the bus at speed x k; log clock
//   lockstep  one thread steps everything in log-time order on memq://, as fast as possible;
//             the output (--record) is bit-identical on every run
//
// Config (strict; `maploc run --print-config` shows every key with its effective value):
//   bus:     {url: "udpm://239.255.76.67:7667?ttl=0", stats_period_s: 1.0,
//             export: {url: "", channels: [STATS_.*, POSE_.*, PLACE_MATCH], decimate: {}, queue: 256},
//             watchdog: {period_ms: 50, stall_ms: 300, stale_factor: 5, stale_min_ms: 200}}
//   modules:
//     <name>:                  # instance name; stats go to STATS_<NAME>
//       type: <registered type>  (default: the instance name)
//       enabled: true
//       rate_hz: <Hz>          # overrides the module's schedule; 0 = event-driven
//       phase_ms: 0            # periodic, threaded modes: deadlines at a common epoch + phase
//                              # + k periods (0 <= phase < period); lockstep ignores it
//       thread: {cpus: [], policy: other|fifo|rr, priority: 0}
//       watchdog: {stall_ms, stale_factor, stale_min_ms}   # defaults: bus.watchdog
//       fault: {stall_after_s: 0, stall_for_s: 0}          # injected stall (threaded modes; tests)
//       ...                    # the module's own keys
#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "maploc/runtime/config.hpp"

namespace maploc::runtime {

struct RunOptions {
  enum class Mode { kLive, kReplay, kLockstep };
  Mode mode = Mode::kLive;
  std::string replay_log;    // --replay
  std::string replay_channels;  // regex of log channels to play ("" = all)
  double speed = 1.0;        // replay speed factor [-]
  std::string record_path;   // write every bus message (lockstep: all but STATS_*) to this log
  double duration_s = 0;     // stop after this long in clock time (0: until the data ends or a signal)
  bool progress = true;      // progress bar on a TTY (offline modes)
  bool quiet = false;        // no summary table
};

struct RunSummary {
  int64_t log_events = 0, log_corrupted = 0, decode_errors = 0, wrong_type = 0;
  bool log_truncated = false;
  std::string problem;  // first input problem (one line), "" when clean
  std::string table;    // human summary
};

class Runtime {
 public:
  /// Creates and configures every enabled module (source modules are skipped when `replay`;
  /// a disabled module is not configured), then checks that no config key is unknown. A module
  /// whose every output channel is in `log_channels` (the channels of the replayed log) is
  /// configured but not run: the log plays its part, as for a source (`maploc eval` passes the
  /// scenario log's channels, so vo and placerec give way to its VO_DELTA and PLACE_MATCH).
  /// Throws maploc::Error.
  Runtime(const ConfigNode& cfg, bool replay, const std::vector<std::string>& log_channels = {});
  ~Runtime();
  /// Runs until the data ends, the duration elapses or `stop` is set. Returns the exit code:
  /// 0 clean, 1 when the input had problems (corrupted/truncated log, undecodable messages).
  int Run(const RunOptions& options, std::atomic<bool>& stop);
  const RunSummary& summary() const { return summary_; }
  std::string EffectiveYaml() const;
  std::vector<std::string> ModuleNames() const;
  /// The modules not run because the log holds their outputs (see the constructor).
  const std::vector<std::string>& SkippedByLog() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  RunSummary summary_;
};

/// Installs SIGINT/SIGTERM handlers that set the returned flag (first signal: clean stop).
std::atomic<bool>& InstallStopSignals();

}  // namespace maploc::runtime
