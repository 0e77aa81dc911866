#pragma once
// Degradation of the filter's motion input (DESIGN: the filter predicts on VO when place
// recognition stalls, and when VO itself is lost it keeps going on a motion prior with a growing
// uncertainty instead of freezing). The bridge sits between VO_DELTA and the filter and fills
// every stretch of time the VO does not describe:
//   - an increment with STATUS_LOST (its motion is meaningless),
//   - a hole between the previous increment's end and the next one's start (messages lost, a
//     camera dropout),
//   - VO silent for longer than `timeout_s` at a filter step (the VO or camera stalled), so the
//     filter keeps publishing while its input is gone,
// with a constant-velocity increment (the last good VO rates, exponentially averaged; measured on
// KITTI 07 in tools/faults/fault_table.py, a yaw rate decaying to zero over 1-3 s did worse with
// 30 % of the frames LOST, 3.4-4.0 m p95 against 2.8 m, and no better over a 5 s dropout) whose
// covariance grows with the time tau since the last good VO as the truth may have moved: a
// velocity error of rel_sigma |v| plus a speed change of accel_sigma tau (Growth below), so the
// particles spread along the road. After
// max_s without VO the bridge holds (no motion) and only widens. When VO returns, the part of its
// increment already bridged is not applied twice. Plain types: no LCM, no clock; lockstep-safe.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "maploc/common/odometry.hpp"
#include "maploc/common/params.hpp"

namespace maploc::mcl {

struct VoBridgeParams {
  double timeout_s = 0.5;        // VO silent this long at a step: bridge up to the step [s]
  double accel_sigma = 1.0;      // longitudinal acceleration std while bridging [m/s^2]
  double yaw_accel_sigma = 0.2;  // yaw acceleration std while bridging [rad/s^2]
  double rel_sigma = 0.1;        // velocity std floor, relative to the speed [-]
  double max_s = 10.0;           // beyond this without VO: hold (no motion), keep widening [s]

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("timeout_s", &timeout_s, "s", "VO silent this long at a step: predict on the motion prior", Positive());
    a->Visit("accel_sigma", &accel_sigma, "m/s^2", "speed change std per second without VO", NonNegative());
    a->Visit("yaw_accel_sigma", &yaw_accel_sigma, "rad/s^2", "yaw-rate change std per second without VO",
             NonNegative());
    a->Visit("rel_sigma", &rel_sigma, "-", "velocity std floor relative to the speed", NonNegative());
    a->Visit("max_s", &max_s, "s", "without VO for longer: hold (no motion) and keep widening", Positive());

  }
};

class VoBridge {
 public:
  explicit VoBridge(const VoBridgeParams& p = VoBridgeParams()) : p_(p) {}

  /// One VO increment in; up to two increments out (a bridge for a hole before it, then the
  /// increment itself, trimmed, or its bridged replacement when LOST). Returns how many.
  int OnVo(const OdometryIncrement& vo, OdometryIncrement out[2]) {
    int n = 0;
    if (have_last_ && vo.utime <= last_utime_) return 0;  // all of it already bridged
    if (have_last_ && have_vel_ && vo.prev_utime > last_utime_ + kHoleUs) out[n++] = Make(last_utime_, vo.prev_utime);
    if (vo.lost() && have_vel_) {
      out[n++] = Make(have_last_ ? std::max(last_utime_, vo.prev_utime) : vo.prev_utime, vo.utime);
    } else {
      OdometryIncrement v = vo;
      const double dt = (vo.utime - vo.prev_utime) * 1e-6;
      const bool finite = std::isfinite(vo.dx) && std::isfinite(vo.dy) && std::isfinite(vo.dheading);
      if (!vo.lost() && dt > 0 && finite) {  // a non-finite one goes on to the filter, which counts it
        if (bridging()) held_tau_s_ = std::max(held_tau_s_, (last_utime_ - last_good_utime_) * 1e-6);
        const double a = have_vel_ ? kVelAlpha : 1.0;
        vx_ += a * (vo.dx / dt - vx_), vy_ += a * (vo.dy / dt - vy_), w_ += a * (vo.dheading / dt - w_);
        have_vel_ = true;
        last_good_utime_ = vo.utime;
        kind_ = vo.kind;
      }
      if (have_last_ && vo.prev_utime < last_utime_ && dt > 0 && finite) {  // the bridge covered its start
        const double keep = (vo.utime - last_utime_) * 1e-6 / dt;
        v.dx *= keep, v.dy *= keep, v.dheading *= keep;
        v.cov *= keep * keep;
        v.prev_utime = last_utime_;
      }
      out[n++] = v;
    }
    last_utime_ = vo.utime;
    last_vo_utime_ = vo.utime;
    have_last_ = true;
    return n;
  }

  /// At a step without VO: true (and *out) when the VO is overdue, bridging up to now_us.
  bool OnSilence(int64_t now_us, OdometryIncrement* out) {
    if (!have_last_ || !have_vel_ || now_us <= last_utime_ ||
        now_us - last_vo_utime_ <= static_cast<int64_t>(p_.timeout_s * 1e6))
      return false;
    *out = Make(last_utime_, now_us);
    last_utime_ = now_us;
    return true;
  }

  /// The prior's own uncertainty of the pose, in the map frame at `heading_rad`: the (x, y,
  /// heading) covariance of a dead-reckoning run of tau seconds (the closed form of Growth), tau =
  /// the time without good VO while bridging, and afterwards the longest such run since the last
  /// absolute fix (VO is relative: it cannot remove what was lost, only a place match can; the
  /// node calls AbsoluteFix()). The node adds it to the filter's covariance, because the filter's
  /// dominant mode is pulled tight again by resampling on the road likelihood, which cannot see
  /// how far along the road the vehicle went.
  Eigen::Matrix3d PriorCovariance(double heading_rad) const {
    Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
    const double tau = bridging() ? (last_utime_ - last_good_utime_) * 1e-6 : held_tau_s_;
    if (tau <= 0) return c;
    const double along = Growth(p_.rel_sigma * std::hypot(vx_, vy_), p_.accel_sigma, 0.0, tau);
    const double ch = std::cos(heading_rad), sh = std::sin(heading_rad);
    Eigen::Matrix2d R;
    R << ch, -sh, sh, ch;
    c.topLeftCorner<2, 2>() = R * Eigen::Vector2d(along, 0.25 * along).asDiagonal() * R.transpose();
    c(2, 2) = Growth(p_.rel_sigma * std::abs(w_), p_.yaw_accel_sigma, 0.0, tau);
    return c;
  }

  /// A place match (an absolute measurement) was applied: the dead-reckoning uncertainty held
  /// since the last bridge is the filter's own again.
  void AbsoluteFix() { held_tau_s_ = 0; }

  /// True while the newest motion fed to the filter is bridged (no good VO since).
  bool bridging() const { return have_last_ && last_utime_ > last_good_utime_; }
  int64_t bridges() const { return bridges_; }
  int64_t bridged_us() const { return bridged_us_; }

 private:
  static constexpr int64_t kHoleUs = 1000;  // a hole shorter than this is a timestamp rounding
  static constexpr double kVelAlpha = 0.3;  // weight of the newest VO rate in the average

  // The variance of a bridged increment over [t0, t1]: the velocity error of the prior is
  // persistent (the car keeps its unknown speed change), so the position error after tau seconds
  // without VO is sigma_v0 tau + accel tau^2 / 2, i.e. variance sigma_v0^2 tau^2 + a^2 tau^4 / 4
  // (the cross term dropped). Successive increments are independent in the filter, so each adds
  // the growth of that variance over its interval: the sum over a stall equals the variance at
  // its end whatever the step length.
  static double Growth(double s0, double a, double tau0, double tau1) {
    auto var = [&](double t) { return s0 * s0 * t * t + 0.25 * a * a * t * t * t * t; };
    return std::max(0.0, var(tau1) - var(tau0));
  }

  OdometryIncrement Make(int64_t t0, int64_t t1) {
    const double dt = (t1 - t0) * 1e-6;
    const double tau1 = (t1 - last_good_utime_) * 1e-6;  // time without good VO at the end [s]
    const double tau0 = std::max(0.0, tau1 - dt);
    const bool hold = tau1 > p_.max_s;
    const double speed = std::hypot(vx_, vy_);
    OdometryIncrement o;
    o.utime = t1;
    o.prev_utime = t0;
    o.status = OdometryStatus::kDegraded;
    o.kind = kind_;
    o.dx = hold ? 0.0 : vx_ * dt;
    o.dy = hold ? 0.0 : vy_ * dt;
    o.dheading = hold ? 0.0 : w_ * dt;
    o.cov.setZero();
    o.cov(0, 0) = std::max(1e-6, Growth(p_.rel_sigma * speed, p_.accel_sigma, tau0, tau1));
    o.cov(1, 1) = std::max(1e-6, 0.25 * o.cov(0, 0));  // lateral: the road constrains it
    o.cov(2, 2) = std::max(1e-8, Growth(p_.rel_sigma * std::abs(w_), p_.yaw_accel_sigma, tau0, tau1));
    ++bridges_;
    bridged_us_ += t1 - t0;
    return o;
  }

  VoBridgeParams p_;
  bool have_last_ = false, have_vel_ = false;
  int64_t last_utime_ = 0, last_good_utime_ = 0;  // end of the motion fed; of the last good VO
  int64_t last_vo_utime_ = 0;                      // the newest VO message, any status
  double held_tau_s_ = 0;  // longest bridged run since the last absolute fix [s]
  double vx_ = 0, vy_ = 0, w_ = 0;  // VO rates [m/s or unit/s, rad/s]
  OdometryKind kind_ = OdometryKind::kStereo;
  int64_t bridges_ = 0, bridged_us_ = 0;
};

}  // namespace maploc::mcl
