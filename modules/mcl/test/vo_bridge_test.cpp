// The VO bridge of the mcl node (node/vo_bridge.hpp): plain types, so tested without the runtime.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "../node/vo_bridge.hpp"

using namespace maploc;
using namespace maploc::mcl;

namespace {
constexpr int64_t kT0 = 1'000'000'000;  // [us]
constexpr int64_t kDt = 100'000;        // 10 Hz [us]

OdometryIncrement Vo(int k, OdometryStatus status = OdometryStatus::kOk) {
  OdometryIncrement o;
  o.prev_utime = kT0 + (k - 1) * kDt;
  o.utime = kT0 + k * kDt;
  o.status = status;
  o.dx = 1.0;  // 10 m/s
  o.dheading = 0.01;  // 0.1 rad/s
  return o;
}
}  // namespace

TEST_CASE("good VO passes through the bridge unchanged", "[vo_bridge]") {
  VoBridge b;
  OdometryIncrement out[2];
  for (int k = 1; k <= 20; ++k) {
    REQUIRE(b.OnVo(Vo(k), out) == 1);
    CHECK(out[0].dx == 1.0);
    CHECK(out[0].utime == Vo(k).utime);
    CHECK(out[0].status == OdometryStatus::kOk);
  }
  CHECK_FALSE(b.bridging());
  CHECK(b.bridges() == 0);
  OdometryIncrement silent;
  CHECK_FALSE(b.OnSilence(Vo(20).utime + kDt, &silent));  // 0.1 s late is not overdue (timeout 0.5 s)
}

TEST_CASE("a LOST increment is replaced by the constant-velocity prior", "[vo_bridge]") {
  VoBridge b;
  OdometryIncrement out[2];
  for (int k = 1; k <= 10; ++k) b.OnVo(Vo(k), out);
  REQUIRE(b.OnVo(Vo(11, OdometryStatus::kLost), out) == 1);
  CHECK(out[0].status == OdometryStatus::kDegraded);
  CHECK(out[0].dx == Approx(1.0));        // 10 m/s for 0.1 s
  CHECK(out[0].dheading == Approx(0.01));
  CHECK(out[0].cov(0, 0) > 0);
  CHECK(b.bridging());
  REQUIRE(b.OnVo(Vo(12), out) == 1);  // VO back: passes through, no longer bridging
  CHECK(out[0].status == OdometryStatus::kOk);
  CHECK_FALSE(b.bridging());
}

TEST_CASE("bridged variance over a stall does not depend on how it is cut", "[vo_bridge]") {
  // The sum of the increments' variances equals the closed form at the stall's end:
  // (rel v tau)^2 + a^2 tau^4 / 4 (vo_bridge.hpp), whatever the step length.
  VoBridgeParams p;
  const double v = 10.0, tau = 3.0;
  const double expect = std::pow(p.rel_sigma * v * tau, 2) + 0.25 * p.accel_sigma * p.accel_sigma * std::pow(tau, 4);
  for (int64_t step_us : {100'000, 250'000, 1'000'000}) {
    VoBridge b(p);
    OdometryIncrement out[2];
    for (int k = 1; k <= 10; ++k) b.OnVo(Vo(k), out);
    const int64_t last = Vo(10).utime;
    double var = 0, dx = 0;
    OdometryIncrement inc;
    // Silence bridging starts once the VO is overdue; the first bridge covers from the last VO.
    for (int64_t now = last + step_us; now <= last + static_cast<int64_t>(tau * 1e6); now += step_us) {
      if (now - last <= static_cast<int64_t>(p.timeout_s * 1e6)) continue;
      REQUIRE(b.OnSilence(now, &inc));
      var += inc.cov(0, 0);
      dx += inc.dx;
    }
    INFO("step " << step_us << " us");
    CHECK(var == Approx(expect).epsilon(1e-9));
    CHECK(dx == Approx(v * tau).epsilon(1e-9));  // constant velocity over the whole stall
  }
}

TEST_CASE("time bridged is not applied twice when VO returns", "[vo_bridge]") {
  VoBridge b;
  OdometryIncrement out[2];
  for (int k = 1; k <= 10; ++k) b.OnVo(Vo(k), out);
  OdometryIncrement inc;
  // Overdue at 0.65 s: bridged up to 0.65 s after frame 10.
  const int64_t now = Vo(10).utime + 650'000;
  REQUIRE(b.OnSilence(now, &inc));
  CHECK(inc.prev_utime == Vo(10).utime);
  CHECK(inc.utime == now);
  // Frames 11-16 arrive late (utime <= now): already covered, dropped.
  for (int k = 11; k <= 16; ++k) CHECK(b.OnVo(Vo(k), out) == 0);
  // Frame 17 covers 0.6-0.7 s: only its last 0.05 s is new.
  REQUIRE(b.OnVo(Vo(17), out) == 1);
  CHECK(out[0].prev_utime == now);
  CHECK(out[0].dx == Approx(0.5));
}

TEST_CASE("a hole between increments is bridged before the next one", "[vo_bridge]") {
  VoBridge b;
  OdometryIncrement out[2];
  for (int k = 1; k <= 10; ++k) b.OnVo(Vo(k), out);
  // Frames 11-14 never arrive (lost in transport): frame 15 starts at 1.4 s.
  REQUIRE(b.OnVo(Vo(15), out) == 2);
  CHECK(out[0].prev_utime == Vo(10).utime);
  CHECK(out[0].utime == Vo(15).prev_utime);
  CHECK(out[0].dx == Approx(4.0));  // 0.4 s at 10 m/s
  CHECK(out[1].dx == 1.0);          // then frame 15 itself
}

TEST_CASE("non-finite VO reaches the filter untouched and does not poison the prior", "[vo_bridge]") {
  VoBridge b;
  OdometryIncrement out[2];
  for (int k = 1; k <= 10; ++k) b.OnVo(Vo(k), out);
  OdometryIncrement bad = Vo(11);
  bad.dx = std::numeric_limits<double>::quiet_NaN();
  REQUIRE(b.OnVo(bad, out) == 1);
  CHECK(std::isnan(out[0].dx));  // the filter rejects and counts it
  REQUIRE(b.OnVo(Vo(12, OdometryStatus::kLost), out) == 1);
  CHECK(std::isfinite(out[0].dx));
  CHECK(out[0].dx == Approx(1.0));
}

TEST_CASE("past max_s the bridge holds and keeps widening", "[vo_bridge]") {
  VoBridgeParams p;
  p.max_s = 2.0;
  VoBridge b(p);
  OdometryIncrement out[2];
  for (int k = 1; k <= 10; ++k) b.OnVo(Vo(k), out);
  OdometryIncrement inc;
  double prev_var = -1;
  REQUIRE(b.OnSilence(Vo(10).utime + 600'000, &inc));  // the first covers 0-0.6 s; then 0.1 s each
  for (int64_t now = Vo(10).utime + 700'000; now <= Vo(10).utime + 4'000'000; now += kDt) {
    REQUIRE(b.OnSilence(now, &inc));
    const double tau = (now - Vo(10).utime) * 1e-6;
    if (tau > p.max_s + 1e-9) CHECK(inc.dx == 0.0);
    if (tau < p.max_s - 1e-9) CHECK(inc.dx == Approx(1.0));
    CHECK(inc.cov(0, 0) > prev_var);  // equal steps: the growth increases with tau
    prev_var = inc.cov(0, 0);
  }
}

TEST_CASE("the prior's covariance is reported while bridging and held until an absolute fix", "[vo_bridge]") {
  VoBridgeParams p;
  VoBridge b(p);
  OdometryIncrement out[2];
  for (int k = 1; k <= 10; ++k) b.OnVo(Vo(k), out);
  CHECK(b.PriorCovariance(0.0).isZero());  // good VO: the filter's covariance alone
  OdometryIncrement inc;
  const int64_t now = Vo(10).utime + 2'000'000;  // 2 s without VO
  REQUIRE(b.OnSilence(now, &inc));
  const double tau = 2.0, v = 10.0;
  const double along = std::pow(p.rel_sigma * v * tau, 2) + 0.25 * p.accel_sigma * p.accel_sigma * std::pow(tau, 4);
  // Heading 90 deg: "along" is the map's y axis.
  const Eigen::Matrix3d c = b.PriorCovariance(M_PI / 2);
  CHECK(c(1, 1) == Approx(along));
  CHECK(c(0, 0) == Approx(0.25 * along));
  CHECK(std::abs(c(0, 1)) < 1e-9 * along);
  // VO returns: relative motion cannot remove the uncertainty gained, so it is held ...
  b.OnVo(Vo(31), out);
  CHECK_FALSE(b.bridging());
  CHECK(b.PriorCovariance(M_PI / 2)(1, 1) == Approx(along));
  // ... until an absolute measurement is applied.
  b.AbsoluteFix();
  CHECK(b.PriorCovariance(M_PI / 2).isZero());
}
