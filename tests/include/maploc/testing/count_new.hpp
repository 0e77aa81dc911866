#pragma once
// A counting replacement of the global operator new for the allocation tests: while
// g_counting is set, every operator new call adds one to g_allocs. A replacement operator new
// must not be inline, so include this header in exactly one source file of a test executable.
// (Tests that must also see malloc, posix_memalign and the like replace those too:
// modules/vo/test/vo_alloc_test.cpp.)
// ASan replaces operator new itself and reports the pairs that bypass it (allocations made inside
// the shared libraries, freed here), so these executables stay out of scripts/sanitize address.
#include <atomic>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#error "count_new.hpp replaces the global operator new; keep its test executable out of the ASan build"
#endif

namespace maploc::testing {
inline std::atomic<long> g_allocs{0};
inline std::atomic<bool> g_counting{false};
}  // namespace maploc::testing

void* operator new(std::size_t n) {
  if (maploc::testing::g_counting.load(std::memory_order_relaxed)) maploc::testing::g_allocs.fetch_add(1);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }  // NOLINT: pairs with the malloc above
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
