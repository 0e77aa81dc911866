#pragma once
// Internals of Runtime shared by runtime.cpp (build, wiring, stats) and executors.cpp (loops).
#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "maploc/module_stats_t.hpp"
#include "maploc/runtime/bus.hpp"
#include "maploc/runtime/bus_export.hpp"
#include "maploc/runtime/clock.hpp"
#include "maploc/runtime/config.hpp"
#include "maploc/runtime/histogram.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/module.hpp"
#include "maploc/runtime/runtime.hpp"

namespace maploc::runtime {

struct ThreadPlacement {
  std::vector<int> cpus;        // CPU indices; empty = any
  std::string policy = "other";  // other | fifo | rr (fifo/rr need CAP_SYS_NICE)
  int priority = 0;             // 1..98 for fifo/rr
};

/// `bus.watchdog` and its per-module override `modules.<m>.watchdog` (see runtime.hpp).
struct WatchdogParams {
  double period_ms = 50;     // how often the watchdog thread looks [ms] (bus.watchdog only)
  double stall_ms = 300;     // a step running longer, or a loop silent for a period + this, is a stall [ms]
  double stale_factor = 5;   // an input silent for this many of its usual intervals is stale [-]
  double stale_min_ms = 200;  // ... and for at least this long [ms]
};

/// `modules.<m>.fault`: injected faults for tests and the fault table (threaded modes only).
struct FaultParams {
  double stall_after_s = 0;  // the first step this long after the start hangs ...
  double stall_for_s = 0;    // ... for this long [s] (0 = no stall)
};

/// What the watchdog thread last concluded about a module (written by it, read by everyone).
enum class WatchdogState : int { kOk = 0, kStaleInput = 1, kStalled = 2 };

struct ModuleSlot {
  std::string name, type, stats_channel;
  std::unique_ptr<Module> module;
  std::unique_ptr<Ports> ports;
  double rate_hz = 0;
  int64_t phase_us = 0;  // periodic: deadlines at epoch + phase + k period (threaded executors)
  ThreadPlacement thread;
  ModuleTiming timing;
  Histogram step_period, step_total, lateness_period, lateness_total;
  int64_t steps = 0, deadline_misses = 0;
  std::array<int64_t, kNumStepStatus> status_counts{};
  PeriodicTimer timer;
  WakeSignal wake;
  std::atomic<bool> ended{false};
  std::unique_ptr<Output<maploc::module_stats_t>> stats;
  int64_t next_stats_us = 0;
  std::thread worker;

  // Watchdog: heartbeats written by the module's thread, verdicts by the watchdog thread; the
  // stats message is published by both (the watchdog while the module cannot), under stats_mu.
  WatchdogParams watchdog;
  FaultParams fault;
  bool fault_done = false;
  int64_t run_start_ns = 0;
  std::atomic<int64_t> step_start_ns{0};  // steady start of the running step, 0 between steps
  std::atomic<int64_t> heartbeat_ns{0};   // steady time the loop last came round
  std::atomic<int> wd_state{0};           // WatchdogState
  std::atomic<int64_t> wd_stalled_ms{0}, wd_stale_mask{0};
  std::atomic<int64_t> last_stats_ns{0};
  std::mutex stats_mu;
  size_t wd_counter_index = 0;            // position of "watchdog_state" in counter_values

  bool periodic() const { return rate_hz > 0; }
  /// One step with timing and status accounting (any executor).
  void RunStep(const StepContext& ctx);
  /// Fills and publishes STATS_<NAME>, then resets the per-period histograms.
  void PublishStats(int64_t now_us);
  /// The per-input counters and ages of the stats message (caller holds stats_mu).
  void FillInputStats(int64_t now_us);
  /// The preallocated stats message (names filled once).
  void PrepareStats();
  /// Watchdog thread: re-publishes the last stats with fresh input counters and its verdict.
  void PublishWatchdogStats(int64_t now_us);
  /// Watchdog thread: the verdict at steady time now_ns; true when it changed.
  bool Watch(int64_t now_ns);
  /// The longest the loop may be silent between heartbeats when healthy [ns].
  int64_t HeartbeatGapNs() const;
};

struct Runtime::Impl {
  ConfigNode cfg;
  bool replay = false;
  std::string bus_url;
  double stats_period_s = 1.0;
  WatchdogParams watchdog;
  std::vector<std::unique_ptr<ModuleSlot>> slots;
  std::vector<std::string> skipped_by_log;  // configured, not run: the replayed log holds their outputs

  std::unique_ptr<Bus> bus;
  BusExportParams export_params;
  std::unique_ptr<BusExport> bus_export;
  std::unique_ptr<Output<maploc::module_stats_t>> export_stats;
  std::unique_ptr<Clock> clock;
  std::unique_ptr<LogWriter> recorder;
  bool record_stats = true;
  std::atomic<bool> stop_modules{false};
  std::atomic<bool> stop_bus{false};
  std::atomic<bool> stop_logging{false};

  void Wire(const RunOptions& opt);
  /// The watchdog thread's loop (threaded modes): verdicts, reports for stalled modules, the
  /// export's counters on STATS_BUS_EXPORT.
  void WatchdogLoop();
  void PublishExportStats(int64_t now_us);
  void PublishConfig();
  void DrainLogs();
  int RunThreaded(const RunOptions& opt, std::atomic<bool>& stop, RunSummary* summary);
  /// The threaded executor's clock: a replay clock at the log's first event, or the wall clock.
  std::unique_ptr<LogReader> StartThreadedClock(const RunOptions& opt);
  /// Stops module workers, the replay, the bus and the logging thread, in that order.
  void StopThreaded(std::thread* bus_thread, std::thread* log_thread, std::thread* replay_thread,
                    std::thread* watchdog_thread);
  int RunLockstep(const RunOptions& opt, std::atomic<bool>& stop, RunSummary* summary);
  void Summarise(RunSummary* summary, const LogReader* log);
};

/// Applies CPU set and scheduling policy to the calling thread; returns "" or a warning.
std::string ApplyThreadPlacement(const ThreadPlacement& p);

}  // namespace maploc::runtime
