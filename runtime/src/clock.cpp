#include "maploc/runtime/clock.hpp"

#include <algorithm>
#include <chrono>
#include <thread>

#include "maploc/common/time.hpp"

namespace maploc::runtime {

namespace {
// Sleeps in slices so a stop request is seen within kSliceUs.
constexpr int64_t kSliceUs = 50000;
bool SleepSteadyUntilNs(int64_t target_ns, const std::atomic<bool>& stop) {
  for (;;) {
    if (stop.load(std::memory_order_relaxed)) return false;
    const int64_t now = SteadyNowNs();
    if (now >= target_ns) return true;
    const int64_t wait = std::min<int64_t>(target_ns - now, kSliceUs * 1000);
    std::this_thread::sleep_until(std::chrono::steady_clock::time_point(
        std::chrono::nanoseconds(now + wait)));
  }
}
}  // namespace

int64_t WallClock::NowUs() const { return WallNowUs(); }

bool WallClock::SleepUntilUs(int64_t t_us, const std::atomic<bool>& stop) const {
  const int64_t delta_ns = (t_us - WallNowUs()) * 1000;
  return SleepSteadyUntilNs(SteadyNowNs() + delta_ns, stop);
}

ReplayClock::ReplayClock(int64_t log_start_us, double speed)
    : log_start_us_(log_start_us), steady_start_ns_(SteadyNowNs()), speed_(speed > 0 ? speed : 1.0) {}

int64_t ReplayClock::NowUs() const {
  return log_start_us_ + static_cast<int64_t>((SteadyNowNs() - steady_start_ns_) * 1e-3 * speed_);
}

bool ReplayClock::SleepUntilUs(int64_t t_us, const std::atomic<bool>& stop) const {
  const int64_t target_ns = steady_start_ns_ + static_cast<int64_t>((t_us - log_start_us_) * 1e3 / speed_);
  return SleepSteadyUntilNs(target_ns, stop);
}

bool ManualClock::SleepUntilUs(int64_t t_us, const std::atomic<bool>& stop) const {
  if (stop.load()) return false;
  if (now_us_.load() < t_us) now_us_.store(t_us);
  return true;
}

}  // namespace maploc::runtime
