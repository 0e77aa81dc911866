#include <catch2/catch.hpp>

#include <random>

#include "maploc/common/result.hpp"
#include "maploc/runtime/histogram.hpp"

using maploc::runtime::Histogram;

TEST_CASE("histogram percentiles match a sorted-array reference within the bucket width", "[histogram]") {
  std::mt19937_64 rng(42);
  std::lognormal_distribution<double> dist(11.0, 1.5);  // ns: ~60 us median, long tail
  for (int trial = 0; trial < 5; ++trial) {
    Histogram h;
    std::vector<double> ref;
    const int n = 1000 + trial * 2371;
    for (int i = 0; i < n; ++i) {
      const int64_t v = static_cast<int64_t>(dist(rng));
      h.Record(v);
      ref.push_back(static_cast<double>(v));
    }
    for (double q : {1.0, 50.0, 90.0, 99.0, 99.9, 100.0}) {
      const double exact = maploc::Percentile(ref, q);
      const double approx = static_cast<double>(h.PercentileNs(q));
      // The reported value is the upper edge of the exact value's bucket: never below it, at most
      // one sub-bucket (1/16 of the power of two below it) above.
      CHECK(approx >= exact);
      CHECK(approx <= exact * (1.0 + 1.0 / Histogram::kSub) + 1.0);
    }
    CHECK(h.max_ns() == static_cast<int64_t>(maploc::Percentile(ref, 100)));
    CHECK(h.count() == n);
  }
}

TEST_CASE("histogram buckets are contiguous and monotone", "[histogram]") {
  for (int b = 1; b < Histogram::kBuckets - 1; ++b) {
    const int64_t hi_prev = Histogram::BucketUpperNs(b - 1);
    CHECK(Histogram::BucketOf(hi_prev) == b - 1);
    CHECK(Histogram::BucketOf(hi_prev + 1) == b);
  }
}

TEST_CASE("histogram small exact values and reset", "[histogram]") {
  Histogram h;
  for (int v = 1; v <= 10; ++v) h.Record(v);
  CHECK(h.PercentileNs(50) == 5);
  CHECK(h.PercentileNs(100) == 10);
  CHECK(h.mean_ns() == Approx(5.5));
  h.Reset();
  CHECK(h.count() == 0);
  CHECK(h.PercentileNs(99) == 0);
}
