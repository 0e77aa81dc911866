#pragma once
// Internals of Runtime shared by runtime.cpp (build, wiring, stats) and executors.cpp (loops).
#include <array>
#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "maploc/module_stats_t.hpp"
#include "maploc/runtime/bus.hpp"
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

struct ModuleSlot {
  std::string name, type, stats_channel;
  std::unique_ptr<Module> module;
  std::unique_ptr<Ports> ports;
  double rate_hz = 0;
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

  bool periodic() const { return rate_hz > 0; }
  /// One step with timing and status accounting (any executor).
  void RunStep(const StepContext& ctx);
  /// Fills and publishes STATS_<NAME>, then resets the per-period histograms.
  void PublishStats(int64_t now_us);
  /// The preallocated stats message (names filled once).
  void PrepareStats();
};

struct Runtime::Impl {
  ConfigNode cfg;
  bool replay = false;
  std::string bus_url;
  double stats_period_s = 1.0;
  std::vector<std::unique_ptr<ModuleSlot>> slots;
  std::vector<std::string> skipped_by_log;  // configured, not run: the replayed log holds their outputs

  std::unique_ptr<Bus> bus;
  std::unique_ptr<Clock> clock;
  std::unique_ptr<LogWriter> recorder;
  bool record_stats = true;
  std::atomic<bool> stop_modules{false};
  std::atomic<bool> stop_bus{false};
  std::atomic<bool> stop_logging{false};

  void Wire(const RunOptions& opt);
  void PublishConfig();
  void DrainLogs();
  int RunThreaded(const RunOptions& opt, std::atomic<bool>& stop, RunSummary* summary);
  /// The threaded executor's clock: a replay clock at the log's first event, or the wall clock.
  std::unique_ptr<LogReader> StartThreadedClock(const RunOptions& opt);
  /// Stops module workers, the replay, the bus and the logging thread, in that order.
  void StopThreaded(std::thread* bus_thread, std::thread* log_thread, std::thread* replay_thread);
  int RunLockstep(const RunOptions& opt, std::atomic<bool>& stop, RunSummary* summary);
  void Summarise(RunSummary* summary, const LogReader* log);
};

/// Applies CPU set and scheduling policy to the calling thread; returns "" or a warning.
std::string ApplyThreadPlacement(const ThreadPlacement& p);

}  // namespace maploc::runtime
