#pragma once
// Preallocated log-linear latency histogram (HdrHistogram's bucket scheme, written from its
// description): values below 2^kSubBits ns have exact buckets; above, each power of two is split
// into 2^kSubBits equal sub-buckets, so a reported percentile is within a relative 1/2^kSubBits
// (6.25 %) above the true nearest-rank value. Record() never allocates and is O(1).
#include <array>
#include <cstdint>

namespace maploc::runtime {

class Histogram {
 public:
  static constexpr int kSubBits = 4;
  static constexpr int kSub = 1 << kSubBits;
  static constexpr int kMaxExp = 42;  // 2^42 ns ~ 73 min: larger values saturate
  static constexpr int kBuckets = kSub + (kMaxExp - kSubBits + 1) * kSub;

  void Record(int64_t value_ns);
  void Reset();
  int64_t count() const { return count_; }
  int64_t max_ns() const { return max_ns_; }
  int64_t min_ns() const { return count_ ? min_ns_ : 0; }
  double mean_ns() const { return count_ ? static_cast<double>(sum_ns_) / count_ : 0.0; }
  /// Nearest-rank percentile, q in [0, 100]: the upper edge of the bucket holding the rank,
  /// clamped to the recorded maximum; 0 when empty.
  int64_t PercentileNs(double q) const;
  double PercentileMs(double q) const { return PercentileNs(q) * 1e-6; }
  double max_ms() const { return max_ns_ * 1e-6; }
  /// Adds another histogram's counts (for period -> total accumulation).
  void Merge(const Histogram& o);

  static int BucketOf(int64_t value_ns);
  static int64_t BucketUpperNs(int bucket);  // largest value mapped to `bucket`

 private:
  std::array<int64_t, kBuckets> counts_{};
  int64_t count_ = 0;
  int64_t sum_ns_ = 0;
  int64_t max_ns_ = 0;
  int64_t min_ns_ = INT64_MAX;
};

/// Per-channel sequence tracking: counts messages missing between consecutive `seq` values.
/// A backwards jump (a publisher restarted, a log looped) restarts tracking and is counted.
struct SeqTracker {
  bool started = false;
  int32_t last_seq = 0;
  int64_t gaps = 0;      // messages missing
  int64_t restarts = 0;  // seq went backwards or repeated
  void Observe(int32_t seq) {
    if (started) {
      const int64_t d = static_cast<int64_t>(seq) - last_seq;
      if (d > 1) gaps += d - 1;
      else if (d <= 0) ++restarts;
    }
    started = true;
    last_seq = seq;
  }
};

}  // namespace maploc::runtime
