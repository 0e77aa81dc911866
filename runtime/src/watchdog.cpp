// The watchdog (threaded modes): one thread that is none of the modules' looks at every module
// every `bus.watchdog.period_ms` and decides
//   stalled      its step has run for more than stall_ms, or its loop has not come round for a
//                period (event-driven: the 100 ms wait) plus stall_ms;
//   stale input  an input that used to arrive every T has been silent for max(k T, stale_min_ms);
// and reports it on the module's own STATS_<NAME> (counters watchdog_state 0 ok / 1 stale input /
// 2 stalled, stalled_ms, stale_inputs = bit i for input i) at once when the verdict changes and
// every stats period while it lasts, since a stalled module cannot publish its own.
#include <chrono>
#include <thread>

#include <spdlog/spdlog.h>

#include "maploc/common/time.hpp"
#include "runtime_impl.hpp"

namespace maploc::runtime {

namespace {
constexpr int64_t kEventWaitNs = 100'000'000;  // the event-driven loop's wait (executors.cpp)
constexpr int kMaxWatchedInputs = 62;           // bits of stale_inputs
}  // namespace

int64_t ModuleSlot::HeartbeatGapNs() const {
  return periodic() ? static_cast<int64_t>(1e9 / rate_hz) : kEventWaitNs;
}

bool ModuleSlot::Watch(int64_t now_ns) {
  const int64_t stall_ns = static_cast<int64_t>(watchdog.stall_ms * 1e6);
  int64_t stalled_ns = 0;
  const int64_t started = step_start_ns.load();
  const int64_t beat = heartbeat_ns.load();
  if (started > 0 && now_ns - started > stall_ns) {
    stalled_ns = now_ns - started;
  } else if (started == 0 && beat > 0 && now_ns - beat > HeartbeatGapNs() + stall_ns) {
    stalled_ns = now_ns - beat;
  }
  int64_t mask = 0;
  const auto& ins = ports->inputs();
  for (size_t i = 0; i < ins.size() && i < static_cast<size_t>(kMaxWatchedInputs); ++i) {
    const int64_t interval = ins[i]->arrival_interval_ns();
    if (interval <= 0) continue;  // not a stream yet
    const double limit_ns = std::max(watchdog.stale_factor * interval, watchdog.stale_min_ms * 1e6);
    if (now_ns - ins[i]->last_arrival_ns() > limit_ns) mask |= int64_t{1} << i;
  }
  const int state = static_cast<int>(stalled_ns > 0   ? WatchdogState::kStalled
                                     : mask != 0      ? WatchdogState::kStaleInput
                                                      : WatchdogState::kOk);
  wd_stalled_ms.store(stalled_ns / 1000000);
  wd_stale_mask.store(mask);
  return wd_state.exchange(state) != state;
}

void ModuleSlot::PublishWatchdogStats(int64_t now_us) {
  std::lock_guard<std::mutex> lock(stats_mu);
  auto& m = stats->msg();
  m.utime = now_us;
  FillInputStats(now_us);
  m.counter_values[wd_counter_index] = wd_state.load();
  m.counter_values[wd_counter_index + 1] = wd_stalled_ms.load();
  m.counter_values[wd_counter_index + 2] = wd_stale_mask.load();
  stats->Publish();
  last_stats_ns.store(SteadyNowNs());
}

void Runtime::Impl::PublishExportStats(int64_t now_us) {
  if (!export_stats) return;
  const BusExportCounts c = bus_export->counts();
  auto& m = export_stats->msg();
  m.utime = now_us;
  m.module = "bus_export";
  m.counter_names = {"matched", "exported", "decimated", "dropped", "errors"};
  m.counter_values = {c.matched, c.exported, c.decimated, c.dropped, c.errors};
  m.num_counters = static_cast<int32_t>(m.counter_names.size());
  export_stats->Publish();
}

void Runtime::Impl::WatchdogLoop() {
  const auto period = std::chrono::nanoseconds(static_cast<int64_t>(watchdog.period_ms * 1e6));
  const int64_t stats_period_ns = static_cast<int64_t>(stats_period_s * 1e9);
  int64_t next_export_stats_ns = SteadyNowNs() + stats_period_ns;
  auto next = std::chrono::steady_clock::now() + period;
  while (!stop_modules.load()) {
    std::this_thread::sleep_until(next);
    next += period;
    const int64_t now = SteadyNowNs();
    for (auto& sp : slots) {
      ModuleSlot& s = *sp;
      if (s.ended.load()) continue;
      const int before = s.wd_state.load();
      const bool changed = s.Watch(now);
      // Stalls on the console too (this thread is not a real-time one); stale inputs only on
      // STATS, since every input goes stale when a replayed log ends.
      if (changed && s.wd_state.load() == static_cast<int>(WatchdogState::kStalled))
        spdlog::warn("watchdog: module {} stalled ({} ms in its step or loop)", s.name, s.wd_stalled_ms.load());
      else if (changed && before == static_cast<int>(WatchdogState::kStalled))
        spdlog::warn("watchdog: module {} runs again", s.name);
      const bool overdue = s.wd_state.load() != 0 && now - s.last_stats_ns.load() >= stats_period_ns;
      if (changed || overdue) s.PublishWatchdogStats(clock->NowUs());
    }
    if (now >= next_export_stats_ns) {
      PublishExportStats(clock->NowUs());
      next_export_stats_ns += stats_period_ns;
    }
  }
  PublishExportStats(clock->NowUs());
}

}  // namespace maploc::runtime
