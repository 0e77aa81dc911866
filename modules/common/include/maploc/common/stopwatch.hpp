#pragma once
// Thread CPU time, for benchmarks and for the time budgets of the cores. On a machine shared with
// other busy processes the wall clock mostly measures the time this thread was not scheduled; the
// thread's CPU clock measures what the work costs. Wall time: Stopwatch in time.hpp.
#include <ctime>

namespace maploc {

/// CPU time consumed so far by the calling thread [ms] (CLOCK_THREAD_CPUTIME_ID).
inline double ThreadCpuNowMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

/// CPU time of the calling thread since construction or the last Restart(); the same interface
/// as Stopwatch (time.hpp). Read it on the thread that started it.
class ThreadCpuStopwatch {
 public:
  ThreadCpuStopwatch() : start_ms_(ThreadCpuNowMs()) {}
  void Restart() { start_ms_ = ThreadCpuNowMs(); }
  double ElapsedMs() const { return ThreadCpuNowMs() - start_ms_; }
  double ElapsedUs() const { return (ThreadCpuNowMs() - start_ms_) * 1e3; }

 private:
  double start_ms_;
};

}  // namespace maploc
