#include "maploc/runtime/histogram.hpp"

#include <algorithm>
#include <cmath>

namespace maploc::runtime {

int Histogram::BucketOf(int64_t v) {
  if (v < 0) v = 0;
  if (v < kSub) return static_cast<int>(v);
  int e = 63 - __builtin_clzll(static_cast<unsigned long long>(v));  // floor(log2 v) >= kSubBits
  if (e > kMaxExp) return kBuckets - 1;
  const int sub = static_cast<int>((v >> (e - kSubBits)) & (kSub - 1));
  return kSub + (e - kSubBits) * kSub + sub;
}

int64_t Histogram::BucketUpperNs(int b) {
  if (b < kSub) return b;
  const int e = (b - kSub) / kSub + kSubBits;
  const int sub = (b - kSub) % kSub;
  const int64_t width = int64_t{1} << (e - kSubBits);
  return (int64_t{1} << e) + (sub + 1) * width - 1;
}

void Histogram::Record(int64_t v) {
  if (v < 0) v = 0;
  ++counts_[BucketOf(v)];
  ++count_;
  sum_ns_ += v;
  max_ns_ = std::max(max_ns_, v);
  min_ns_ = std::min(min_ns_, v);
}

void Histogram::Reset() { *this = Histogram(); }

void Histogram::Merge(const Histogram& o) {
  for (int i = 0; i < kBuckets; ++i) counts_[i] += o.counts_[i];
  count_ += o.count_;
  sum_ns_ += o.sum_ns_;
  max_ns_ = std::max(max_ns_, o.max_ns_);
  min_ns_ = std::min(min_ns_, o.min_ns_);
}

int64_t Histogram::PercentileNs(double q) const {
  if (count_ == 0) return 0;
  // Nearest rank: the smallest value with at least ceil(q/100 * N) values <= it (rank >= 1).
  const int64_t rank = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(q / 100.0 * count_)));
  int64_t seen = 0;
  for (int b = 0; b < kBuckets; ++b) {
    seen += counts_[b];
    if (seen >= rank) return std::min(BucketUpperNs(b), max_ns_);
  }
  return max_ns_;
}

}  // namespace maploc::runtime
