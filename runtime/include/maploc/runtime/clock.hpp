#pragma once
// The one clock interface (DESIGN §5). Modules get `now` from the StepContext, never from a
// clock of their own, so the same module runs on wall time (live), on log time scaled to the wall
// (replay x k) and on a stepped log time (lockstep, tests).
#include <atomic>
#include <cstdint>

namespace maploc::runtime {

class Clock {
 public:
  virtual ~Clock() = default;
  /// Current time [us since the Unix epoch] (wall or log time).
  virtual int64_t NowUs() const = 0;
  /// Sleeps until NowUs() >= t_us; returns false early (without reaching t_us) when `stop` is set.
  virtual bool SleepUntilUs(int64_t t_us, const std::atomic<bool>& stop) const = 0;
};

/// Wall time (system clock); sleeps are converted to the steady clock so they never drift.
class WallClock : public Clock {
 public:
  int64_t NowUs() const override;
  bool SleepUntilUs(int64_t t_us, const std::atomic<bool>& stop) const override;
};

/// Log time played at `speed` x real time: now = log_start + (steady - steady_start) * speed.
class ReplayClock : public Clock {
 public:
  ReplayClock(int64_t log_start_us, double speed);
  int64_t NowUs() const override;
  bool SleepUntilUs(int64_t t_us, const std::atomic<bool>& stop) const override;
  double speed() const { return speed_; }

 private:
  int64_t log_start_us_;
  int64_t steady_start_ns_;
  double speed_;
};

/// A clock that moves only when told (lockstep replay, tests). Sleeping jumps to the target.
class ManualClock : public Clock {
 public:
  explicit ManualClock(int64_t start_us = 0) : now_us_(start_us) {}
  int64_t NowUs() const override { return now_us_.load(); }
  bool SleepUntilUs(int64_t t_us, const std::atomic<bool>& stop) const override;
  void Set(int64_t t_us) { now_us_.store(t_us); }
  void Advance(int64_t dt_us) { now_us_.fetch_add(dt_us); }

 private:
  mutable std::atomic<int64_t> now_us_;
};

/// Absolute-deadline period accounting (no drift: deadline k is start + k * period). After a
/// step that ended at `now_us`, Advance() moves to the next deadline in the future and returns
/// how many deadlines were missed entirely (skipped, not run late one after another).
class PeriodicTimer {
 public:
  PeriodicTimer() = default;
  PeriodicTimer(int64_t start_us, int64_t period_us) : next_us_(start_us), period_us_(period_us) {}
  int64_t next_deadline_us() const { return next_us_; }
  int64_t period_us() const { return period_us_; }
  int64_t Advance(int64_t now_us) {
    next_us_ += period_us_;
    int64_t missed = 0;
    if (now_us > next_us_) {  // a step may start exactly on its deadline
      missed = (now_us - next_us_ - 1) / period_us_ + 1;
      next_us_ += missed * period_us_;
    }
    missed_total_ += missed;
    return missed;
  }
  int64_t missed_total() const { return missed_total_; }

 private:
  int64_t next_us_ = 0;
  int64_t period_us_ = 1;
  int64_t missed_total_ = 0;
};

}  // namespace maploc::runtime
