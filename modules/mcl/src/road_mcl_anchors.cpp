// Long-lived place anchors of the road filter (road_mcl.hpp; off with far_anchors = 0, the
// default): the place anchors that left the trajectory window stay in the window likelihood,
// with variances that grow with the travel beyond the window, until they no longer constrain.
//
// The idea: the window (100 m) holds the anchors of the matches received while it was driven; at
// a sparse place-recognition rate (0.1-0.2 Hz, matches 100-200 m apart) it holds at most one. An
// anchor's VO pose is known in the odometry frame, so its position in the current body frame is
// known for as long as it is kept, at the price of the VO drift accrued since: the particle's
// transform (scale, heading, heading-rate bias un-bending) is fitted on the window, and the drift
// beyond it is the anchor's extra uncertainty (RoadMclParams, "Long-lived place anchors").
//
// The error of a kept anchor is split along its chord q / |q| (the VO scale error scales q) and
// across it (a heading error rotates q about the vehicle): log(exp(-e_par^2 / (2 s_par^2) -
// e_perp^2 / (2 s_perp^2)) + f), the window anchors' robust term with two sigmas. An aliased
// match far from every particle shifts all weights alike, as in the window; the place hypotheses
// (road_mcl_hypotheses.cpp) are judged on the same term through AddPlaceCosts.
//
// Why it is off: on the simulated drives it made the sparse rows worse, not better (seed 1 of
// 00 05 07 09 at 0.1 and 0.2 Hz, modules/mcl/README.md). The information of a match is already
// carried by the cloud once its anchor leaves the window: the prediction moves the particles with
// the same VO whose drift the kept anchor's sigma describes, so scoring the anchor again counts
// that evidence twice, with errors that the kept anchors share (one VO drift), and the cloud is
// pulled by the VO's drift realisation instead.
//
// With place_evidence_once the kept anchors weigh only the place hypotheses (the main cloud's
// score leaves the anchors out): this extension needs it off.
//
// Place evidence once (place_evidence_once, on by default; the last two functions): each
// confident on-road match weighs the main cloud once, as pending evidence, instead of as a window
// anchor re-scored at every update (road_mcl.hpp for the why and the figures). A match is the
// same evidence as the last one only at the same node and the same position: keyed on the node
// id alone, the tests' matches (one id, positions along the road: place anchors against a biased
// VO, place injection) were weighed once in all, and the cloud drifted with the VO (4.9 m and
// 6.7 m against their 3 m bounds); in the simulated drives a node's position is fixed, so they are
// unchanged bit for bit. A match the cloud does not see (place_once_unseen_as_anchor) stays a
// window anchor: weighed once against a cloud that is far from it, it would give every particle
// the floor and its evidence would be lost, where a window anchor keeps scoring the particles
// that reach it.
//
// Storage is reserved at construction (ring, path, per-anchor arrays, the score scratch): the
// steady state does not allocate.
#include <algorithm>
#include <cmath>

#include <Eigen/Core>

#include "maploc/mcl/road_mcl.hpp"
#include "maploc/mcl/sampling.hpp"

namespace maploc::mcl {
namespace {

// Largest travel beyond the window the sigma table covers [m] (an anchor is forgotten at the
// latest there, whatever far_anchor_max_sigma_m says).
constexpr double kMaxBeyondM = 2000.0;

// Variance of the lateral offset x(D) = int_0^D theta after D metres [m^2], theta the heading
// error: d beta = -beta / c dl + OU noise (stationary std sigma_b, unknown at the window's end),
// d theta = beta dl + white (sigma_w / sqrt(m)), d x = theta dl. The 3x3 covariance of (beta,
// theta, x) is propagated in 1 m steps; out[k] = Var x(k * step).
void LateralVariance(double sigma_b, double corr_m, double sigma_w, double step_m, size_t n, std::vector<double>* out) {
  const double dl = 1.0, rho = std::exp(-dl / corr_m);
  Eigen::Matrix3d p = Eigen::Matrix3d::Zero(), f;
  p(0, 0) = sigma_b * sigma_b;
  f << rho, 0, 0, dl, 1, 0, 0, dl, 1;
  const Eigen::Matrix3d q =
      Eigen::Vector3d(sigma_b * sigma_b * (1.0 - rho * rho), sigma_w * sigma_w * dl, 0.0).asDiagonal();
  const int per_step = std::max(1, static_cast<int>(std::lround(step_m / dl)));
  out->assign(n, 0.0);
  for (size_t k = 1; k < n; ++k) {
    for (int it = 0; it < per_step; ++it) p = f * p * f.transpose() + q;
    (*out)[k] = p(2, 2);
  }
}

}  // namespace

void RoadMcl::FarAnchorsConfigure() {
  if (params_.place_evidence_once) score_log_w_.reserve(static_cast<size_t>(params_.num_particles));
  if (params_.far_anchors <= 0 || params_.place_sigma_m <= 0) return;
  // The variance tables every table_step_m of travel beyond the window, along the chord (scale)
  // and across it (heading), up to the first step where either sigma exceeds
  // far_anchor_max_sigma_m (the anchor is forgotten there).
  const double step = far_.table_step_m;
  const size_t n_max = static_cast<size_t>(kMaxBeyondM / step) + 1;
  std::vector<double> lat;
  LateralVariance(params_.heading_bias_std_rad_per_m, params_.heading_bias_corr_m,
                  params_.far_anchor_heading_noise_rad_per_sqrt_m, step, n_max, &lat);
  const double ss = params_.far_anchor_scale_std, cs = params_.far_anchor_scale_corr_m;
  const double sm = params_.log_scale_noise_per_sqrt_m;
  const double sp2 = params_.place_sigma_m * params_.place_sigma_m;
  const double limit = params_.far_anchor_max_sigma_m * params_.far_anchor_max_sigma_m;
  for (size_t k = 0; k < n_max; ++k) {
    const double d = static_cast<double>(k) * step, x = d / cs;
    const double perp = sp2 + lat[k];
    const double stereo = sp2 + 2.0 * ss * ss * cs * cs * (x - 1.0 + std::exp(-x));
    const double mono = sp2 + sm * sm * d * d * d / 3.0;
    if (perp > limit) break;
    if (stereo <= limit && far_.var_stereo.size() == k) far_.var_stereo.push_back(stereo);
    if (mono <= limit && far_.var_mono.size() == k) far_.var_mono.push_back(mono);
    far_.var_perp.push_back(perp);
  }
  const size_t ring = static_cast<size_t>(params_.max_place_anchors + params_.far_anchors);
  far_.ring.reserve(ring);
  for (std::vector<float>* v : {&far_.qx, &far_.qy, &far_.jx, &far_.jy, &far_.ux, &far_.uy, &far_.inv_par,
                                &far_.inv_perp, &far_.mx, &far_.my})
    v->resize(static_cast<size_t>(params_.far_anchors));
  const double span_m = params_.window_length_m + step * static_cast<double>(far_.var_perp.size());
  far_.path.reserve(static_cast<size_t>(span_m / params_.far_anchor_path_spacing_m) + 16);
}

void RoadMcl::FarAnchorsClear() {
  far_.ring.clear();
  far_.path.clear();
  far_.scored = 0;
}

// After window_.AddAnchor: the anchor the window took (if it took one) joins the ring.
void RoadMcl::FarAnchorsAdd() {
  if (far_.ring.capacity() == 0) return;  // off (far_anchors or place_sigma_m 0): nothing reserved
  const std::vector<TrajectoryWindow::PlaceAnchor>& wa = window_.anchors();
  if (wa.empty() || wa.back().travel_m != window_.travel_m()) return;  // spaced out by the window
  const TrajectoryWindow::PlaceAnchor& a = wa.back();
  if (!far_.ring.empty() && far_.ring.back().travel_m == a.travel_m && far_.ring.back().x_m == a.x_m &&
      far_.ring.back().y_m == a.y_m)
    return;
  if (far_.ring.size() == far_.ring.capacity()) far_.ring.erase(far_.ring.begin());
  far_.ring.push_back(a);
}

// Every step after the VO increment: the coarse VO path, and the anchors that are forgotten
// (sigma beyond the table, or more than far_anchors beyond the window).
void RoadMcl::FarAnchorsRecordPath() {
  if (far_.path.capacity() == 0) return;  // off: nothing reserved
  const double travel = window_.travel_m();
  if (far_.path.empty() || travel - far_.path.back().travel_m >= params_.far_anchor_path_spacing_m) {
    if (far_.path.size() == far_.path.capacity()) far_.path.erase(far_.path.begin());
    far_.path.push_back({window_.odo_x(), window_.odo_y(), travel});
  }
  const double window_start = FarAnchorsWindowStart();
  double var_par, var_perp;
  size_t beyond = 0;
  while (beyond < far_.ring.size() && far_.ring[beyond].travel_m < window_start) ++beyond;
  size_t drop = 0;
  while (drop < beyond && (beyond - drop > static_cast<size_t>(params_.far_anchors) ||
                           !FarAnchorVariance(travel - far_.ring[drop].travel_m - window_.window_m(), &var_par, &var_perp)))
    ++drop;
  if (drop > 0) {
    far_.ring.erase(far_.ring.begin(), far_.ring.begin() + static_cast<std::ptrdiff_t>(drop));
    far_.forgotten += static_cast<int64_t>(drop);
  }
  // The path is needed back to the oldest anchor only (one point older for the last segment).
  const double keep_from = far_.ring.empty() ? travel : far_.ring.front().travel_m;
  size_t old = 0;
  while (old + 1 < far_.path.size() && far_.path[old + 1].travel_m <= keep_from) ++old;
  if (old > 0) far_.path.erase(far_.path.begin(), far_.path.begin() + static_cast<std::ptrdiff_t>(old));
}

// Travel of the oldest anchor the window still holds (those from it on are scored there); the
// current travel when it holds none.
double RoadMcl::FarAnchorsWindowStart() const {
  const std::vector<TrajectoryWindow::PlaceAnchor>& wa = window_.anchors();
  return wa.empty() ? window_.travel_m() + 1.0 : wa.front().travel_m;
}

// The variances along and across the chord of an anchor `beyond_m` past the window's oldest
// point [m^2]; false when it is forgotten.
bool RoadMcl::FarAnchorVariance(double beyond_m, double* var_par, double* var_perp) const {
  const std::vector<double>& var = mono_ ? far_.var_mono : far_.var_stereo;
  const size_t k = static_cast<size_t>(std::ceil(std::max(0.0, beyond_m) / far_.table_step_m));
  if (k >= var.size() || k >= far_.var_perp.size()) return false;
  *var_par = var[k];
  *var_perp = far_.var_perp[k];
  return true;
}

// Before a measurement update: the body-frame position of every anchor beyond the window, its
// bend d q / d beta (the coarse path walked back from the vehicle like the window's J,
// trajectory_window.cpp: the particle's beta un-bends the far path with the same lever l as the
// window; a lever saturating beyond the window, L + c (1 - exp(-(l - L) / c)) for the bias'
// correlation c, measured worse on 07 at 0.1 Hz: 1.64 m mean against 1.57 m), the unit chord
// q / |q| and the two variances.
void RoadMcl::FarAnchorsRebuild() {
  far_.scored = 0;
  if (params_.far_anchors <= 0 || far_.ring.empty()) return;
  const double travel = window_.travel_m(), L = window_.window_m(), window_start = FarAnchorsWindowStart();
  const double c = std::cos(window_.odo_h()), s = std::sin(window_.odo_h());
  const double ox = window_.odo_x(), oy = window_.odo_y(), scale = std::max(scale_mean_, 1e-6);
  auto body = [&](double x, double y, double* rx, double* ry) {
    *rx = c * (x - ox) + s * (y - oy);
    *ry = -s * (x - ox) + c * (y - oy);
  };
  double prev_x = 0, prev_y = 0, l = 0, jx = 0, jy = 0;
  size_t p = far_.path.size();
  for (size_t m = far_.ring.size(); m-- > 0;) {
    const TrajectoryWindow::PlaceAnchor& a = far_.ring[m];
    if (a.travel_m >= window_start) continue;  // still in the window: scored there
    while (p > 0 && far_.path[p - 1].travel_m > a.travel_m) {  // the path points newer than it
      --p;
      double rx, ry;
      body(far_.path[p].x, far_.path[p].y, &rx, &ry);
      const double vx = rx - prev_x, vy = ry - prev_y, seg = std::hypot(vx, vy) * scale;
      const double k = l + 0.5 * seg;
      jx += k * -vy;
      jy += k * vx;
      l += seg;
      prev_x = rx;
      prev_y = ry;
    }
    double var_par, var_perp;
    if (!FarAnchorVariance(travel - a.travel_m - L, &var_par, &var_perp) || far_.scored >= far_.qx.size()) break;
    double rx, ry;
    body(a.odo_x, a.odo_y, &rx, &ry);
    const double vx = rx - prev_x, vy = ry - prev_y, seg = std::hypot(vx, vy) * scale;
    const double k = l + 0.5 * seg, norm = std::max(std::hypot(rx, ry), 1e-9);
    const size_t i = far_.scored++;
    far_.qx[i] = static_cast<float>(rx);
    far_.qy[i] = static_cast<float>(ry);
    far_.jx[i] = static_cast<float>(jx + k * -vy);
    far_.jy[i] = static_cast<float>(jy + k * vx);
    far_.ux[i] = static_cast<float>(rx / norm);
    far_.uy[i] = static_cast<float>(ry / norm);
    far_.inv_par[i] = static_cast<float>(1.0 / (2.0 * var_par));
    far_.inv_perp[i] = static_cast<float>(1.0 / (2.0 * var_perp));
    far_.mx[i] = static_cast<float>(a.x_m);
    far_.my[i] = static_cast<float>(a.y_m);
  }
}

// log(exp(-e_par^2 / (2 s_par^2) - e_perp^2 / (2 s_perp^2)) + f) per kept anchor beyond the
// window, e split along and across the anchor's chord as the particle maps it, for the particles
// in x_ ... b_ (the main cloud, or a hypothesis' swapped in).
void RoadMcl::AddFarAnchorCosts(std::vector<double>* log_w) const {
  const size_t na = far_.scored;
  if (na == 0) return;
  const double f = params_.place_outlier_floor;
  for (size_t i = 0; i < x_.size(); ++i) {
    const double ch = std::cos(h_[i]), sh = std::sin(h_[i]);
    const double c = ch * s_[i], sn = sh * s_[i];
    const double bi = b_[i];
    double acc = 0;
    for (size_t m = 0; m < na; ++m) {
      const double px = far_.qx[m] + bi * far_.jx[m], py = far_.qy[m] + bi * far_.jy[m];
      const double ex = x_[i] + c * px - sn * py - far_.mx[m];
      const double ey = y_[i] + sn * px + c * py - far_.my[m];
      const double ux = ch * far_.ux[m] - sh * far_.uy[m], uy = sh * far_.ux[m] + ch * far_.uy[m];
      const double e_par = ex * ux + ey * uy, e_perp = ey * ux - ex * uy;
      acc += std::log(std::exp(-e_par * e_par * far_.inv_par[m] - e_perp * e_perp * far_.inv_perp[m]) + f);
    }
    (*log_w)[i] += acc;
  }
}

// place_evidence_once: a confident on-road match at another node than the last one weighs the main
// cloud's current poses once, log(exp(-d^2 / (2 sp^2)) + f), into the pending evidence
// (road_mcl.hpp: kept until a resample draws from it, never counted twice), and its window anchor
// (anchor_kept: the window took one) then scores only the hypotheses. A match the cloud does not
// see (sum_i w_i exp(-d_i^2 / (2 sp^2)) < f) stays a window anchor instead
// (place_once_unseen_as_anchor): weighed once, it would give every particle about the floor.
void RoadMcl::AddPlaceEvidenceOnce(const PlaceMatch& place, bool anchor_kept) {
  if (!params_.place_evidence_once || params_.place_sigma_m <= 0 || x_.empty()) return;
  // The same database entry again (node and its position) is the same error: a standing or slow
  // vehicle, or a burst that repeats one look-alike node.
  const bool same = last_evidence_.Is(place);
  last_evidence_.Set(place);
  const double f = params_.place_outlier_floor;
  if (!same && params_.place_once_unseen_as_anchor) {
    // Unseen (the cloud-averaged likelihood term below the floor): left a window anchor.
    double seen = 0;
    for (size_t i = 0; i < x_.size(); ++i) seen += w_[i] * PlaceGaussian(i, place);
    if (seen < f) return;
  }
  if (anchor_kept) window_.MarkNewestAnchorWeighed();
  if (same) return;
  if (pending_log_w_.size() != x_.size()) pending_log_w_.assign(x_.size(), 0.0);
  for (size_t i = 0; i < x_.size(); ++i) pending_log_w_[i] += std::log(PlaceGaussian(i, place) + f);
}

double RoadMcl::PlaceGaussian(size_t i, const PlaceMatch& place) const {
  const double sa = params_.place_sigma_m, sc = params_.place_cross_sigma_m;
  const double ex = x_[i] - place.x, ey = y_[i] - place.y;
  if (sc == sa) return std::exp(-(ex * ex + ey * ey) / (2.0 * sa * sa));  // isotropic
  // The node's heading gives the road's axis whatever the particle's heading error (after a
  // camera dropout the bridged heading can be off by 90 degrees); the sign does not matter.
  const double axis = place.heading_known && std::isfinite(place.heading_rad) ? place.heading_rad : h_[i];
  const double c = std::cos(axis), sn = std::sin(axis);
  const double ea = c * ex + sn * ey, ec = c * ey - sn * ex;
  return std::exp(-ea * ea / (2.0 * sa * sa) - ec * ec / (2.0 * sc * sc));
}

// place_evidence_once: the main cloud's window score with the anchors (chamfer in log_w_ plus
// AddPlaceCosts), the score the place hypotheses are compared with (road_mcl_hypotheses.cpp).
double RoadMcl::MainScoreWithAnchors() {
  score_log_w_.assign(log_w_.begin(), log_w_.end());
  AddPlaceCosts(&score_log_w_);
  return LogMeanExp(score_log_w_.data(), score_log_w_.size());
}

}  // namespace maploc::mcl
