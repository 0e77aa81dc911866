#include <catch2/catch.hpp>

#include <random>
#include <vector>

#include "maploc/placerec/l1.hpp"

using namespace maploc::placerec;

TEST_CASE("SIMD L1 distance equals the scalar loop for every length", "[placerec][l1]") {
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> u(0, 255);
  for (size_t n : {0u, 1u, 15u, 16u, 17u, 63u, 64u, 65u, 200u, 3456u, 3457u, 20736u}) {
    std::vector<uint8_t> a(n + 1), b(n + 1);
    for (size_t i = 0; i <= n; ++i) { a[i] = uint8_t(u(rng)); b[i] = uint8_t(u(rng)); }
    // Unaligned start (offset 1) too: descriptors inside a frame buffer need not be aligned.
    INFO("n = " << n);
    CHECK(L1Distance(a.data(), b.data(), n) == L1DistanceScalar(a.data(), b.data(), n));
    CHECK(L1Distance(a.data() + 1, b.data() + 1, n) == L1DistanceScalar(a.data() + 1, b.data() + 1, n));
  }
}

TEST_CASE("SIMD L1 distance at the extremes", "[placerec][l1]") {
  std::vector<uint8_t> zeros(3456, 0), full(3456, 255);
  CHECK(L1Distance(zeros.data(), full.data(), 3456) == 255u * 3456u);
  CHECK(L1Distance(full.data(), zeros.data(), 3456) == 255u * 3456u);
  CHECK(L1Distance(full.data(), full.data(), 3456) == 0u);
}
