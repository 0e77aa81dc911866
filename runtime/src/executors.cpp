// The executors of DESIGN §4/§5: threaded (live, replay x k) and lockstep.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <regex>
#include <thread>

#include <spdlog/spdlog.h>

#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/runtime/progress.hpp"
#include "runtime_impl.hpp"

namespace maploc::runtime {

namespace {
// Lockstep without a log starts its clock here (2011-09-30 12:00 UTC, the day KITTI 06 was
// recorded) so that runs are reproducible and utimes look like real capture times.
constexpr int64_t kLockstepStartUtime = 1317384000000000;
// After the data ends, downstream modules finish what is in their mailboxes: the run stops once
// every mailbox has been empty for kSettleMs (messages still in flight on the bus), or after
// kMaxDrainMs whatever happens.
constexpr int64_t kSettleMs = 300;
constexpr int64_t kMaxDrainMs = 5000;

bool AnyPending(const ModuleSlot& s) {
  for (const auto& in : s.ports->inputs())
    if (in->Pending()) return true;
  return false;
}

/// Channel filter of --replay-channels (full match, like LCM subscriptions).
struct ChannelFilter {
  explicit ChannelFilter(const std::string& re) : all(re.empty()) {
    if (all) return;
    try {
      regex = std::regex(re);
    } catch (const std::regex_error& e) {
      throw Error("--replay-channels '" + re + "' is not a valid regular expression: " + e.what());
    }
  }
  bool Pass(const std::string& channel) const { return all || std::regex_match(channel, regex); }
  bool all;
  std::regex regex;
};

int64_t PeriodUs(double rate_hz) { return std::max<int64_t>(1, std::llround(1e6 / rate_hz)); }

// epoch_us: the common time origin of the periodic modules' deadlines, so a module's phase_ms
// places its steps relative to the others' (e.g. the filter half a period after the camera).
void ModuleLoop(ModuleSlot& s, const Clock& clock, const std::atomic<bool>& stop, double stats_period_s,
                int64_t epoch_us) {
  const std::string warning = ApplyThreadPlacement(s.thread);
  if (!warning.empty()) spdlog::warn("module {}: {}", s.name, warning);  // before the real-time loop
  const int64_t stats_period_us = static_cast<int64_t>(stats_period_s * 1e6);
  s.run_start_ns = SteadyNowNs();
  s.heartbeat_ns.store(s.run_start_ns);
  s.next_stats_us = clock.NowUs() + stats_period_us;
  auto maybe_stats = [&](int64_t now) {
    if (now < s.next_stats_us) return;
    s.PublishStats(now);
    while (s.next_stats_us <= now) s.next_stats_us += stats_period_us;
  };
  if (s.periodic()) {
    // A thread that starts after its first deadline joins at the next one (no miss counted).
    const int64_t period = PeriodUs(s.rate_hz), now0 = clock.NowUs();
    int64_t first = epoch_us + s.phase_us;
    if (now0 > first) first += ((now0 - first + period - 1) / period) * period;
    s.timer = PeriodicTimer(first, period);
    int64_t missed = 0;
    while (!stop.load() && !s.ended.load()) {
      const int64_t deadline = s.timer.next_deadline_us();
      if (!clock.SleepUntilUs(deadline, stop)) break;
      s.heartbeat_ns.store(SteadyNowNs());
      const int64_t now = clock.NowUs();
      s.lateness_period.Record((now - deadline) * 1000);
      s.lateness_total.Record((now - deadline) * 1000);
      s.RunStep(StepContext{now, deadline, missed, false});
      missed = s.timer.Advance(clock.NowUs());
      s.deadline_misses += missed;
      s.heartbeat_ns.store(SteadyNowNs());
      maybe_stats(now);
    }
  } else {
    while (!stop.load() && !s.ended.load()) {
      s.wake.WaitUntil(std::chrono::steady_clock::now() + std::chrono::milliseconds(100));
      s.heartbeat_ns.store(SteadyNowNs());
      // Bounded so a module that leaves an input unread cannot spin this thread.
      for (int round = 0; round < 64 && AnyPending(s) && !stop.load(); ++round) {
        const int64_t now = clock.NowUs();
        s.RunStep(StepContext{now, now, 0, false});
        s.heartbeat_ns.store(SteadyNowNs());
      }
      maybe_stats(clock.NowUs());
    }
  }
  s.PublishStats(clock.NowUs());
}
bool AnySourceModule(const std::vector<std::unique_ptr<ModuleSlot>>& slots) {
  bool has_sources = false;
  for (auto& s : slots) has_sources = has_sources || s->module->IsSource();
  return has_sources;
}

bool AnySourceRunning(const std::vector<std::unique_ptr<ModuleSlot>>& slots) {
  bool live_source = false;
  for (auto& s : slots) live_source = live_source || (s->module->IsSource() && !s->ended.load());
  return live_source;
}

bool AnyMailboxPending(const std::vector<std::unique_ptr<ModuleSlot>>& slots) {
  bool pending = false;
  for (auto& s : slots) pending = pending || AnyPending(*s);
  return pending;
}

/// The threaded executor's end of data: the replay thread has played the whole log, or (live,
/// no log) every source module has ended. Then downstream modules get kSettleMs of empty
/// mailboxes, at most kMaxDrainMs, to finish.
class EndOfData {
 public:
  EndOfData(const std::vector<std::unique_ptr<ModuleSlot>>& slots, bool replaying)
      : slots_(slots), replaying_(replaying), has_sources_(AnySourceModule(slots)) {}

  /// True once the run should stop (polled every 20 ms).
  bool Reached(bool replay_done) {
    const bool sources_done = has_sources_ && !AnySourceRunning(slots_);
    const bool data_ended = (replaying_ && replay_done) || (!replaying_ && sources_done);
    if (data_ended && data_end_ns_ == 0) data_end_ns_ = SteadyNowNs();
    if (data_end_ns_ == 0) return false;
    // Let downstream modules empty their mailboxes (bounded, so a stuck module cannot hang us).
    const int64_t since_ms = (SteadyNowNs() - data_end_ns_) / 1000000;
    return (!AnyMailboxPending(slots_) && since_ms >= kSettleMs) || since_ms >= kMaxDrainMs;
  }

 private:
  const std::vector<std::unique_ptr<ModuleSlot>>& slots_;
  bool replaying_;
  bool has_sources_;
  int64_t data_end_ns_ = 0;
};

/// Plays a log into the bus at the replay clock's pace (its own thread).
void ReplayLoop(LogReader* log, const ChannelFilter& filter, const Clock& clock, Bus* bus,
                const std::atomic<bool>& stop, const std::atomic<bool>& stop_modules, bool progress,
                std::atomic<bool>* done) {
  ProgressBar bar("replay", log->file_size(), progress);
  LogEvent ev;
  while (!stop.load() && !stop_modules.load() && log->Next(&ev)) {
    if (!filter.Pass(ev.channel)) continue;
    if (!clock.SleepUntilUs(ev.timestamp_us, stop_modules)) break;
    bus->PublishRaw(ev.channel, ev.data.data(), ev.data.size());
    bar.Update(log->offset());
  }
  bar.Finish();
  *done = true;
}
}  // namespace

std::unique_ptr<LogReader> Runtime::Impl::StartThreadedClock(const RunOptions& opt) {
  std::unique_ptr<LogReader> log;
  if (opt.mode == RunOptions::Mode::kReplay) {
    log = std::make_unique<LogReader>(opt.replay_log);
    LogEvent first;
    if (!log->Next(&first)) throw Error("log " + opt.replay_log + " has no readable event");
    log->Rewind();
    clock = std::make_unique<ReplayClock>(first.timestamp_us, opt.speed);
  } else {
    clock = std::make_unique<WallClock>();
  }
  return log;
}

void Runtime::Impl::StopThreaded(std::thread* bus_thread, std::thread* log_thread, std::thread* replay_thread,
                                 std::thread* watchdog_thread) {
  stop_modules = true;
  for (auto& s : slots) s->wake.Notify();
  for (auto& s : slots)
    if (s->worker.joinable()) s->worker.join();
  if (watchdog_thread->joinable()) watchdog_thread->join();
  if (replay_thread->joinable()) replay_thread->join();
  for (auto& s : slots) s->module->Finish();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the bus thread records the final STATS
  stop_bus = true;
  bus_thread->join();
  if (bus_export) bus_export->Stop();  // publishes what the bus thread queued
  stop_logging = true;
  log_thread->join();
  if (recorder) recorder->Flush();
}

int Runtime::Impl::RunThreaded(const RunOptions& opt, std::atomic<bool>& stop, RunSummary* summary) {
  const ChannelFilter filter(opt.replay_channels);
  std::unique_ptr<LogReader> log = StartThreadedClock(opt);
  Wire(opt);
  stop_modules = false;
  stop_bus = false;
  stop_logging = false;
  std::thread bus_thread([this] {
    while (!stop_bus.load()) bus->Handle(50);
  });
  std::thread log_thread([this] {
    while (!stop_logging.load()) {
      DrainLogs();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    DrainLogs();
  });
  PublishConfig();
  const int64_t start_us = clock->NowUs();
  const int64_t epoch_us = start_us + 10000;  // every module thread is up by then
  for (auto& sp : slots) {
    ModuleSlot* s = sp.get();
    s->worker = std::thread([this, s, epoch_us] { ModuleLoop(*s, *clock, stop_modules, stats_period_s, epoch_us); });
  }
  std::thread watchdog_thread([this] { WatchdogLoop(); });
  std::atomic<bool> replay_done{log == nullptr};
  std::thread replay_thread;
  if (log) {
    replay_thread = std::thread(
        [&] { ReplayLoop(log.get(), filter, *clock, bus.get(), stop, stop_modules, opt.progress, &replay_done); });
  }
  EndOfData end(slots, log != nullptr);
  while (!stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (opt.duration_s > 0 && clock->NowUs() - start_us >= static_cast<int64_t>(opt.duration_s * 1e6)) break;
    if (end.Reached(replay_done.load())) break;
  }
  if (stop.load()) spdlog::info("stop requested: shutting down");
  StopThreaded(&bus_thread, &log_thread, &replay_thread, &watchdog_thread);
  Summarise(summary, log.get());
  return summary->problem.empty() ? 0 : 1;
}

namespace {
/// The lockstep executor's state: one thread, a manual clock, the log's next event and the
/// periodic modules' deadlines merged in time order (events first on a tie).
class Lockstep {
 public:
  Lockstep(std::vector<std::unique_ptr<ModuleSlot>>& slots, Bus* bus, ManualClock* clock)
      : slots_(slots), bus_(bus), clock_(clock) {}

  /// Opens the replay log (if any) and starts the clock at its first event.
  void OpenLog(const std::string& path) {
    if (path.empty()) return;
    log_ = std::make_unique<LogReader>(path);
    have_event_ = log_->Next(&ev_);
    if (!have_event_) throw Error("log " + path + " has no readable event");
    clock_->Set(ev_.timestamp_us);
  }
  void SetBus(Bus* bus) { bus_ = bus; }
  const LogReader* log() const { return log_.get(); }

  /// Runs event-driven modules until no message is in flight.
  void Drain() {
    for (int guard = 0; guard < 100000; ++guard) {
      bool any = false;
      while (bus_->Handle(0) > 0) any = true;
      for (auto& s : slots_) {
        if (s->periodic() || !AnyPending(*s)) continue;
        s->RunStep(StepContext{clock_->NowUs(), clock_->NowUs(), 0, true});
        any = true;
      }
      if (!any) return;
    }
  }

  /// The periodic module with the earliest deadline (first in config order on a tie), or null.
  ModuleSlot* NextPeriodic() const {
    ModuleSlot* next = nullptr;
    for (auto& s : slots_)
      if (s->periodic() && !s->ended.load() &&
          (next == nullptr || s->timer.next_deadline_us() < next->timer.next_deadline_us()))
        next = s.get();
    return next;
  }

  /// True when the data is over: the log has ended and periodic modules have had one more period
  /// each to consume the last inputs, or (no log) no source module runs any more.
  bool DataOver(const ModuleSlot* next) {
    if (log_ && !have_event_) {
      if (log_end_us_ < 0) {
        int64_t max_period = 0;
        for (auto& s : slots_)
          if (s->periodic()) max_period = std::max(max_period, s->timer.period_us());
        log_end_us_ = clock_->NowUs() + max_period;
      }
      if (next == nullptr || next->timer.next_deadline_us() > log_end_us_) return true;
    }
    return !log_ && !AnySourceRunning(slots_);
  }

  /// One step in time order: the log's next event, or the next periodic module's deadline.
  /// False when there is neither.
  bool Advance(ModuleSlot* next, const ChannelFilter& filter, ProgressBar* bar) {
    if (have_event_ && (next == nullptr || ev_.timestamp_us <= next->timer.next_deadline_us())) {
      if (ev_.timestamp_us > clock_->NowUs()) clock_->Set(ev_.timestamp_us);
      if (filter.Pass(ev_.channel)) {
        bus_->PublishRaw(ev_.channel, ev_.data.data(), ev_.data.size());
        Drain();
      }
      have_event_ = log_->Next(&ev_);
      bar->Update(log_->offset());
      return true;
    }
    if (next == nullptr) return false;
    const int64_t deadline = next->timer.next_deadline_us();
    clock_->Set(deadline);
    next->RunStep(StepContext{deadline, deadline, 0, true});
    next->timer.Advance(deadline);
    Drain();
    return true;
  }

 private:
  std::vector<std::unique_ptr<ModuleSlot>>& slots_;
  Bus* bus_;
  ManualClock* clock_;
  std::unique_ptr<LogReader> log_;
  LogEvent ev_;
  bool have_event_ = false;
  int64_t log_end_us_ = -1;
};
}  // namespace

int Runtime::Impl::RunLockstep(const RunOptions& opt, std::atomic<bool>& stop, RunSummary* summary) {
  auto manual = std::make_unique<ManualClock>(kLockstepStartUtime);
  ManualClock* mclock = manual.get();
  clock = std::move(manual);
  bus_url = "memq://";  // private to this process: nothing else can perturb the order
  record_stats = false;  // STATS hold wall-clock step times: not reproducible, not recorded
  const ChannelFilter filter(opt.replay_channels);
  Lockstep step(slots, nullptr, mclock);
  step.OpenLog(opt.replay_log);
  if (!step.log() && !AnySourceModule(slots))
    throw Error("lockstep needs --replay LOG or a source module (e.g. camera) in the config");
  Wire(opt);
  step.SetBus(bus.get());
  const int64_t t0 = mclock->NowUs();
  for (auto& s : slots)
    if (s->periodic()) s->timer = PeriodicTimer(t0, PeriodUs(s->rate_hz));
  PublishConfig();
  step.Drain();
  ProgressBar bar("lockstep", step.log() ? step.log()->file_size() : 0, opt.progress);
  while (!stop.load()) {
    ModuleSlot* next = step.NextPeriodic();
    if (step.DataOver(next)) break;
    if (opt.duration_s > 0 && mclock->NowUs() - t0 >= static_cast<int64_t>(opt.duration_s * 1e6)) break;
    if (!step.Advance(next, filter, &bar)) break;
  }
  bar.Finish();
  for (auto& s : slots) s->module->Finish();
  step.Drain();
  DrainLogs();
  if (recorder) recorder->Flush();
  Summarise(summary, step.log());
  return summary->problem.empty() ? 0 : 1;
}

}  // namespace maploc::runtime
