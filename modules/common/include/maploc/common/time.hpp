#pragma once
// Monotonic time for measuring durations (never for message stamps: those are `utime`).
#include <chrono>
#include <cstdint>

namespace maploc {

inline int64_t SteadyNowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch()).count();
}
inline int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch()).count();
}
inline int64_t WallNowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch()).count();
}

/// Elapsed time since construction or the last Restart().
class Stopwatch {
 public:
  Stopwatch() : start_ns_(SteadyNowNs()) {}
  void Restart() { start_ns_ = SteadyNowNs(); }
  double ElapsedMs() const { return (SteadyNowNs() - start_ns_) * 1e-6; }
  double ElapsedUs() const { return (SteadyNowNs() - start_ns_) * 1e-3; }

 private:
  int64_t start_ns_;
};

}  // namespace maploc
