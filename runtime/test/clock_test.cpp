#include <catch2/catch.hpp>

#include "maploc/runtime/clock.hpp"

using maploc::runtime::ManualClock;
using maploc::runtime::PeriodicTimer;

TEST_CASE("periodic timer keeps absolute deadlines when steps are on time", "[clock]") {
  PeriodicTimer t(1000, 100);
  for (int k = 0; k < 50; ++k) {
    CHECK(t.next_deadline_us() == 1000 + 100 * k);  // start + k * period: no drift
    CHECK(t.Advance(t.next_deadline_us() + 37) == 0);  // the step took 37 us
  }
  CHECK(t.missed_total() == 0);
}

TEST_CASE("periodic timer counts missed periods with a fake clock", "[clock]") {
  ManualClock clock(0);
  PeriodicTimer t(0, 100);
  // Step at 0 that runs until 250: deadlines 100 and 200 are missed, the next is 300.
  clock.Set(250);
  CHECK(t.Advance(clock.NowUs()) == 2);
  CHECK(t.next_deadline_us() == 300);
  // Ending exactly on the next deadline is on time: that step starts at its deadline.
  clock.Set(400);
  CHECK(t.Advance(clock.NowUs()) == 0);
  CHECK(t.next_deadline_us() == 400);
  // 10 us past the next deadline (500): that one is missed, 600 is next.
  clock.Set(510);
  CHECK(t.Advance(clock.NowUs()) == 1);
  CHECK(t.next_deadline_us() == 600);
  CHECK(t.missed_total() == 3);
}

TEST_CASE("manual clock sleeps by jumping and honours stop", "[clock]") {
  ManualClock clock(10);
  std::atomic<bool> stop{false};
  CHECK(clock.SleepUntilUs(500, stop));
  CHECK(clock.NowUs() == 500);
  CHECK(clock.SleepUntilUs(100, stop));  // never goes back
  CHECK(clock.NowUs() == 500);
  stop = true;
  CHECK_FALSE(clock.SleepUntilUs(900, stop));
}
