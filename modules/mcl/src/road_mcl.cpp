#include "maploc/mcl/road_mcl.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include "maploc/common/error.hpp"
#include "maploc/common/se2.hpp"
#include "maploc/mcl/sampling.hpp"

#include "chamfer_kernels.hpp"

namespace maploc::mcl {
namespace {

TrajectoryWindowSettings WindowSettings(const RoadMclParams& p) {
  TrajectoryWindowSettings w;
  w.length_m = p.window_length_m;
  w.spacing_m = p.window_spacing_m;
  w.max_points = static_cast<size_t>(std::max(p.max_window_points, 0));
  w.lane_offset_m = p.lane_offset_m;
  w.max_anchors = static_cast<size_t>(std::max(p.max_place_anchors, 0));
  w.anchor_spacing_m = p.place_anchor_spacing_m;
  w.far_length_m = p.window_far_length_m;
  w.far_spacing_m = p.window_far_spacing_m;
  return w;
}

}  // namespace

RoadMcl::RoadMcl(const RoadMclParams& params, const RoadField& field)
    : params_(params), field_(field), rng_(params.seed), window_(WindowSettings(params)),
      global_window_(GlobalWindowSettings(params)) {
  std::string err;
  if (!params_.Validate(&err)) throw Error("RoadMclParams: " + err);
  if (!field_.valid()) throw Error("RoadMcl: the road distance map is empty");
  x_.reserve(params_.num_particles);
  last_.state = FilterState::kNotInitialized;
  FarAnchorsConfigure();  // long-lived place anchors (road_mcl_anchors.cpp)
}

void RoadMcl::Reset() {
  x_.clear(); y_.clear(); h_.clear(); s_.clear(); b_.clear(); w_.clear();
  pending_log_w_.clear();
  ClearWindow();
  state_ = FilterState::kNotInitialized;
  mutual_disagree_ = 0;
  GlobalClear();
  off_map_ = false;
  FarAnchorsClear();
  last_evidence_ = PlaceEntry();
  corroborated_ = true;
  bridged_s_ = 0;
  best_cost_m_ = fit_bad_since_m_ = std::numeric_limits<double>::quiet_NaN();
}

// The window restarts, and with it the off-map test (road_mcl_offmap.cpp) of its tail and the
// place hypotheses (they are judged on the window).
void RoadMcl::ClearWindow() {
  window_.Clear();
  off_map_ = false;
  rejoining_ = false;
  ClearHypotheses();
}

// ---------------------------------------------------------------------------------------------
// Scale (GGD / UGD)
// ---------------------------------------------------------------------------------------------

double RoadMcl::ScalePrior(const OdometryIncrement& vo) const {
  if (vo.kind != OdometryKind::kMono) return 1.0;
  return (vo.ground_scale > 0 && std::isfinite(vo.ground_scale)) ? vo.ground_scale
                                                                 : params_.mono_scale_prior;
}

void RoadMcl::InitScale(double prior) {
  if (!mono_) {
    scale_mean_ = 1.0;
    scale_std_ = params_.stereo_scale_std;
  } else {
    scale_mean_ = prior;
    scale_std_ = params_.mono_scale_prior_rel_std * prior;
  }
  // UGD interval of the earlier work: U(0.5, 2) x prior (algorithms.md §3.5b table).
  ugd_a_ = mono_ ? params_.ugd_low * prior : scale_mean_ - std::sqrt(3.0) * scale_std_;
  ugd_b_ = mono_ ? params_.ugd_high * prior : scale_mean_ + std::sqrt(3.0) * scale_std_;
}

double RoadMcl::SampleScale() {
  if (mono_ && params_.scale_model == ScaleModel::kUgd)
    return ugd_a_ + (ugd_b_ - ugd_a_) * u01_(rng_);
  // GGD: S ~ N(ES, DS), kept positive.
  return std::max(0.05 * scale_mean_, scale_mean_ + scale_std_ * n01_(rng_));
}

void RoadMcl::EstimateScale() {
  double sw = 0, m = 0;
  for (size_t i = 0; i < s_.size(); ++i) { sw += w_[i]; m += w_[i] * s_[i]; }
  if (!(sw > 0)) return;
  m /= sw;
  double v = 0;
  for (size_t i = 0; i < s_.size(); ++i) v += w_[i] * (s_[i] - m) * (s_[i] - m);
  v /= sw;
  scale_mean_ = m;
  const double floor = params_.min_scale_rel_std * m;
  scale_std_ = std::max(std::sqrt(v), floor);
  // UGD: the moment-matched interval [a, b] (Jiang 2017's "parameter estimation" of [a, b]).
  ugd_a_ = m - std::sqrt(3.0) * scale_std_;
  ugd_b_ = m + std::sqrt(3.0) * scale_std_;
}

void RoadMcl::RedrawScales() {
  if (params_.scale_redraw_fraction <= 0) return;
  for (size_t i = 0; i < s_.size(); ++i)
    if (u01_(rng_) < params_.scale_redraw_fraction) s_[i] = static_cast<float>(SampleScale());
}

// ---------------------------------------------------------------------------------------------
// Initialisation
// ---------------------------------------------------------------------------------------------

bool RoadMcl::CollectPlaceCells(double px, double py, double sigma) {
  // Candidate road cells within 3 sigma of the place, weighted by the Gaussian of the place
  // uncertainty (paper A: "only the nearby on-road area will be considered").
  const double r = 3.0 * sigma;
  const double res = field_.resolution_m;
  const int ix0 = static_cast<int>(std::floor((px - r - field_.x0_m) / res));
  const int iy0 = static_cast<int>(std::floor((py - r - field_.y0_m) / res));
  const int ix1 = static_cast<int>(std::ceil((px + r - field_.x0_m) / res));
  const int iy1 = static_cast<int>(std::ceil((py + r - field_.y0_m) / res));
  const float on_road = static_cast<float>(params_.init_on_road_cell_factor * res);
  place_cells_.clear();
  place_cum_.clear();
  double total = 0;
  const double inv2s2 = 1.0 / (2.0 * sigma * sigma);
  for (int iy = std::max(iy0, 0); iy <= std::min(iy1, field_.height - 1); ++iy)
    for (int ix = std::max(ix0, 0); ix <= std::min(ix1, field_.width - 1); ++ix) {
      if (field_.Cell(ix, iy) > on_road) continue;
      const Eigen::Vector2d c = field_.CellCentre(ix, iy);
      const double d2 = (c - Eigen::Vector2d(px, py)).squaredNorm();
      if (d2 > r * r) continue;
      place_cells_.push_back(c);
      total += std::exp(-d2 * inv2s2);
      place_cum_.push_back(total);
    }
  return !place_cells_.empty();
}

void RoadMcl::DrawNearPlace(double place_heading, bool heading_known, float* x, float* y, float* h) {
  const double res = field_.resolution_m;
  const double u = u01_(rng_) * place_cum_.back();
  const size_t k = std::min<size_t>(std::lower_bound(place_cum_.begin(), place_cum_.end(), u) - place_cum_.begin(),
                                    place_cells_.size() - 1);
  const double cx = place_cells_[k].x() + (u01_(rng_) - 0.5) * res;
  const double cy = place_cells_[k].y() + (u01_(rng_) - 0.5) * res;
  double tangent = field_.tangent_heading_rad ? field_.tangent_heading_rad(cx, cy) : 0.0;
  // The vehicle is parallel to the road: tangent or tangent + pi. With a known driving
  // direction take the one within 90 deg of it, else both with equal probability.
  if (heading_known) {
    if (std::cos(tangent - place_heading) < 0) tangent += M_PI;
  } else if (u01_(rng_) < 0.5) {
    tangent += M_PI;
  }
  *x = static_cast<float>(cx);
  *y = static_cast<float>(cy);
  *h = static_cast<float>(WrapAngle(tangent + params_.init_heading_sigma_rad * n01_(rng_)));
}

bool RoadMcl::InitFromPlace(double px, double py, double place_heading, bool heading_known,
                            double scale_prior, double sigma_m) {
  if (!CollectPlaceCells(px, py, sigma_m > 0.0 ? sigma_m : params_.init_sigma_m)) {
    ++counters_.out_of_map;
    return false;
  }
  InitScale(scale_prior);
  const size_t n = params_.num_particles;
  x_.resize(n); y_.resize(n); h_.resize(n); s_.resize(n); b_.resize(n); w_.assign(n, 1.0f / n);
  for (size_t i = 0; i < n; ++i) {
    b_[i] = static_cast<float>(params_.heading_bias_std_rad_per_m * n01_(rng_));
    DrawNearPlace(place_heading, heading_known, &x_[i], &y_[i], &h_[i]);
    s_[i] = static_cast<float>(SampleScale());
  }
  ClearWindow();
  pending_log_w_.clear();
  corroborated_ = true;  // TryInitialise and MutualCheck then wait for a second match
  evidence_travel_m_ = window_.travel_m();  // a place or a fix (fit_lost_quiet_m counts from here)
  ++counters_.inits;
  state_ = FilterState::kInitializing;
  return true;
}

bool RoadMcl::InitFromPose(const PosePrior& pose, double scale_prior) {
  const bool finite = std::isfinite(pose.x) && std::isfinite(pose.y) && std::isfinite(pose.heading_rad) &&
                      std::isfinite(pose.sigma_m) && std::isfinite(pose.heading_sigma_rad) && pose.sigma_m >= 0 &&
                      pose.heading_sigma_rad >= 0;
  if (!finite || !field_.Inside(pose.x, pose.y)) {
    ++counters_.out_of_map;
    return false;
  }
  InitScale(scale_prior);
  const size_t n = params_.num_particles;
  x_.resize(n); y_.resize(n); h_.resize(n); s_.resize(n); b_.resize(n); w_.assign(n, 1.0f / n);
  for (size_t i = 0; i < n; ++i) {
    b_[i] = static_cast<float>(params_.heading_bias_std_rad_per_m * n01_(rng_));
    x_[i] = static_cast<float>(pose.x + pose.sigma_m * n01_(rng_));
    y_[i] = static_cast<float>(pose.y + pose.sigma_m * n01_(rng_));
    h_[i] = static_cast<float>(WrapAngle(pose.heading_rad + pose.heading_sigma_rad * n01_(rng_)));
    s_[i] = static_cast<float>(SampleScale());
  }
  ClearWindow();
  pending_log_w_.clear();
  corroborated_ = true;  // not from one place match
  evidence_travel_m_ = window_.travel_m();  // a prior (fit_lost_quiet_m counts from here)
  ++counters_.inits;
  ++counters_.fix_used;
  state_ = FilterState::kInitializing;
  return true;
}

size_t RoadMcl::InitExhaustive(double scale_prior) {
  InitScale(scale_prior);
  const int step = std::max(1, static_cast<int>(std::lround(params_.exhaustive_spacing_m / field_.resolution_m)));
  const float on_road = static_cast<float>(params_.init_on_road_cell_factor * field_.resolution_m * step);
  x_.clear(); y_.clear(); h_.clear(); s_.clear(); b_.clear();
  const int nh = params_.exhaustive_headings;
  for (int iy = 0; iy < field_.height; iy += step)
    for (int ix = 0; ix < field_.width; ix += step) {
      if (field_.Cell(ix, iy) > on_road) continue;
      const Eigen::Vector2d c = field_.CellCentre(ix, iy);
      for (int k = 0; k < nh; ++k) {
        x_.push_back(static_cast<float>(c.x()));
        y_.push_back(static_cast<float>(c.y()));
        h_.push_back(static_cast<float>(WrapAngle(-M_PI + 2.0 * M_PI * k / nh)));
        s_.push_back(static_cast<float>(SampleScale()));
        b_.push_back(static_cast<float>(params_.heading_bias_std_rad_per_m * n01_(rng_)));
      }
    }
  w_.assign(x_.size(), x_.empty() ? 0.0f : 1.0f / x_.size());
  ClearWindow();
  pending_log_w_.clear();
  corroborated_ = true;  // not from one place match
  ++counters_.inits;
  state_ = FilterState::kInitializing;
  return x_.size();
}

void RoadMcl::SetParticles(const std::vector<ParticlePose>& p) {
  const size_t n = p.size();
  x_.resize(n); y_.resize(n); h_.resize(n); s_.resize(n); b_.assign(n, 0.0f); w_.assign(n, n ? 1.0f / n : 0.0f);
  for (size_t i = 0; i < n; ++i) {
    x_[i] = p[i].x; y_[i] = p[i].y; h_[i] = p[i].heading_rad; s_[i] = p[i].scale;
  }
  pending_log_w_.clear();
  if (state_ == FilterState::kNotInitialized) state_ = FilterState::kInitializing;
}

void RoadMcl::SetWindow(const std::vector<Eigen::Vector2f>& q) { window_.SetBody(q); }

// ---------------------------------------------------------------------------------------------
// Prediction and trajectory window
// ---------------------------------------------------------------------------------------------

bool RoadMcl::AddPlaceAnchor(double x_m, double y_m) {
  if (params_.place_sigma_m <= 0) return false;
  // With the place hypotheses on, a match far from the estimate (the last one) is spaced apart
  // from the others only: an aliased match does not take the anchor slot of the next correct one,
  // and it still scores the hypotheses (all particles of the main cloud get its floor alike).
  const bool far = params_.hypothesis_particles > 0 && last_.state != FilterState::kNotInitialized &&
                   std::hypot(x_m - last_.x, y_m - last_.y) > params_.mutual_check_eps_m;
  const bool kept = window_.AddAnchor(x_m, y_m, far ? 1 : 0);
  FarAnchorsAdd();  // kept beyond the window (road_mcl_anchors.cpp)
  return kept;
}

void RoadMcl::InjectNearPlace(double px, double py, double node_heading) {
  const size_t n = x_.size();
  const size_t m = static_cast<size_t>(params_.place_inject_fraction * static_cast<double>(n));
  if (m == 0) return;
  // Injected particles carry no landmark evidence of their own: they start from the least
  // favoured pending value so that they earn their weight from the window.
  const bool pending = pending_log_w_.size() == n;
  const double pending_min = pending ? *std::min_element(pending_log_w_.begin(), pending_log_w_.end()) : 0.0;
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  const float sigma = static_cast<float>(params_.place_inject_sigma_m);
  for (size_t j = 0; j < m; ++j) {
    const size_t dst = pick(rng_), src = pick(rng_);
    h_[dst] = h_[src]; s_[dst] = s_[src]; b_[dst] = b_[src];
    if (std::isfinite(node_heading)) {  // the node's heading, in the copy's driving direction
      const double flip = std::abs(WrapAngle(node_heading - h_[src])) > M_PI / 2 ? M_PI : 0.0;
      h_[dst] = static_cast<float>(WrapAngle(node_heading + flip + params_.init_heading_sigma_rad * n01_(rng_)));
    }
    x_[dst] = static_cast<float>(px) + sigma * static_cast<float>(n01_(rng_));
    y_[dst] = static_cast<float>(py) + sigma * static_cast<float>(n01_(rng_));
    w_[dst] = 1.0f / static_cast<float>(n);
    if (pending) pending_log_w_[dst] = pending_min;
  }
  double sum = 0;
  for (float v : w_) sum += v;
  if (sum > 0) for (float& v : w_) v = static_cast<float>(v / sum);
}

void RoadMcl::AddPlaceCosts(std::vector<double>* log_w, bool skip_weighed) const {
  // log(exp(-d^2 / (2 sp^2)) + f) per anchor: the particle's transformed past pose m = t + s R q
  // against the matched place; then the anchors kept beyond the window (road_mcl_anchors.cpp).
  if (!skip_weighed) AddFarAnchorCosts(log_w);
  const std::vector<float>& ax = window_.ax();
  const std::vector<float>& ay = window_.ay();
  const std::vector<float>& ajx = window_.ajx();
  const std::vector<float>& ajy = window_.ajy();
  const std::vector<TrajectoryWindow::PlaceAnchor>& anchors = window_.anchors();
  const size_t na = ax.size();
  if (na == 0) return;
  const double inv = 1.0 / (2.0 * params_.place_sigma_m * params_.place_sigma_m);
  const double f = params_.place_outlier_floor;
  for (size_t i = 0; i < x_.size(); ++i) {
    const double c = std::cos(h_[i]) * s_[i], sn = std::sin(h_[i]) * s_[i];
    const double bi = b_[i];
    double acc = 0;
    for (size_t m = 0; m < na; ++m) {
      if (skip_weighed && anchors[m].weighed_once) continue;
      const double px = ax[m] + bi * ajx[m], py = ay[m] + bi * ajy[m];
      const double ex = x_[i] + c * px - sn * py - anchors[m].x_m;
      const double ey = y_[i] + sn * px + c * py - anchors[m].y_m;
      acc += std::log(std::exp(-(ex * ex + ey * ey) * inv) + f);
    }
    (*log_w)[i] += acc;
  }
}

void RoadMcl::PredictParticles(double dx, double dy, double dheading, const Eigen::Matrix3d& cov,
                               double noise_factor) {
  const double d_raw = std::hypot(dx, dy);
  const double d_m = d_raw * scale_mean_;
  // Sigma_X: the VO's own covariance when it gives one, else the configured fraction.
  double sxx, sxy, syy, shh;
  if (cov(0, 0) > 0 && cov(1, 1) > 0 && std::isfinite(cov.sum())) {
    sxx = cov(0, 0); sxy = cov(0, 1); syy = cov(1, 1); shh = std::max(0.0, cov(2, 2));
  } else {
    const double sd = params_.trans_noise_frac * d_raw;
    sxx = syy = sd * sd; sxy = 0; shh = 0;
  }
  // Cholesky of the 2x2 Sigma_X.
  const double l11 = std::sqrt(sxx), l21 = sxy / std::max(l11, 1e-12),
               l22 = std::sqrt(std::max(0.0, syy - l21 * l21));
  const double sd_lat = noise_factor * params_.lateral_noise_m_per_sqrt_m * std::sqrt(d_m);
  const double sd_h = std::sqrt(shh + std::pow(noise_factor * params_.heading_noise_rad_per_sqrt_m, 2) * d_m);
  // Stereo too: the VO scale error drifts along the drive (scale bias and drift of the VO).
  const double sd_ls = noise_factor * (mono_ ? params_.log_scale_noise_per_sqrt_m : params_.stereo_log_scale_noise_per_sqrt_m) * std::sqrt(d_m);
  const double nf = noise_factor;
  // Stereo scale as an Ornstein-Uhlenbeck process about 1 (stereo_scale_corr_m > 0): log s <-
  // rho log s + sd_ls_ou n, stationary std stereo_scale_std; else the random walk above.
  // Only while no place anchor is in the window: anchors select the scale all along, and then the
  // walk follows the VO's scale error without the OU's pull towards 1.
  const bool scale_ou = !mono_ && params_.stereo_scale_corr_m > 0 && window_.anchors().empty();
  const double rho_s = scale_ou ? std::exp(-d_m / params_.stereo_scale_corr_m) : 1.0;
  const double sd_ls_ou = scale_ou ? nf * params_.stereo_scale_std * std::sqrt(std::max(0.0, 1.0 - rho_s * rho_s)) : 0.0;
  // OU step over d_m: b <- rho b + std sqrt(1 - rho^2) n.
  const double rho_b = std::exp(-d_m / params_.heading_bias_corr_m);
  const double sd_b = params_.heading_bias_std_rad_per_m * std::sqrt(std::max(0.0, 1.0 - rho_b * rho_b));
  for (size_t i = 0; i < x_.size(); ++i) {
    // GGD sample: Y = S X, X ~ N(EX, Sigma_X), S the particle's scale (eq. 6).
    const double n1 = n01_(rng_), n2 = n01_(rng_);
    const double xx = dx + nf * l11 * n1;
    const double xy = dy + nf * (l21 * n1 + l22 * n2);
    const double s = s_[i];
    const double dh = dheading - b_[i] * d_m;  // heading-rate bias removed
    const double hm = h_[i] + 0.5 * dh;         // midpoint heading of the step
    const double c = std::cos(hm), sn = std::sin(hm);
    const double lat = sd_lat * n01_(rng_);
    x_[i] += static_cast<float>(s * (c * xx - sn * xy) - sn * lat);
    y_[i] += static_cast<float>(s * (sn * xx + c * xy) + c * lat);
    h_[i] = static_cast<float>(WrapAngle(h_[i] + dh + sd_h * n01_(rng_)));
    if (sd_b > 0) b_[i] = static_cast<float>(rho_b * b_[i] + sd_b * n01_(rng_));
    if (scale_ou)
      s_[i] = static_cast<float>(std::exp(rho_s * std::log(s) + sd_ls_ou * n01_(rng_)));
    else if (sd_ls > 0)
      s_[i] = static_cast<float>(s * std::exp(sd_ls * n01_(rng_)));
  }
}

// ---------------------------------------------------------------------------------------------
// Measurement: chamfer matching against the road distance map
// ---------------------------------------------------------------------------------------------

void RoadMcl::ComputeChamferCosts(std::vector<float>* costs) const {
  const std::vector<float>& jx = window_.jx();
  const std::vector<float>& jy = window_.jy();
  const size_t n = x_.size(), k = window_.qx().size();
  costs->resize(n);
  if (k == 0) {
    std::fill(costs->begin(), costs->end(), 0.0f);
    return;
  }
  const float inv_res = static_cast<float>(1.0 / field_.resolution_m);
  const float* qx = window_.qx().data();
  const float* qy = window_.qy().data();
  // Beta bins: window k of the table is q + beta_k J (J = 0 for a window given by SetWindow).
  // With the bias off the loop reads q itself.
  const bool bent = jx.size() == k && jy.size() == k && params_.heading_bias_std_rad_per_m > 0;
  const int nb = bent ? kBiasBins : 1;
  const double b_lo = -4.0 * params_.heading_bias_std_rad_per_m;
  const double b_step = bent ? -2.0 * b_lo / (kBiasBins - 1) : 1.0;
  if (bent) {
    qxb_.resize(static_cast<size_t>(nb) * k);
    qyb_.resize(static_cast<size_t>(nb) * k);
    for (int bi = 0; bi < nb; ++bi) {
      const float beta = static_cast<float>(b_lo + bi * b_step);
      float* ox = qxb_.data() + static_cast<size_t>(bi) * k;
      float* oy = qyb_.data() + static_cast<size_t>(bi) * k;
      for (size_t j = 0; j < k; ++j) {
        ox[j] = qx[j] + beta * jx[j];
        oy[j] = qy[j] + beta * jy[j];
      }
    }
  }
  // Per particle the grid coordinates of m_k = t + s R(h) q_k, in cells, as the 2x3 affine map
  // g = a + B q (float), and the window bin of its beta; the point loop runs in a kernel of
  // chamfer_kernels.cpp (scalar or SIMD, chosen at run time from the CPU; all kernels give the
  // same costs bit for bit). Scratch per thread: this is a const method, road_mcl.hpp unchanged.
  thread_local std::vector<float> affine;
  thread_local std::vector<int> bins;
  affine.resize(4 * n);
  float* const ax = affine.data();
  float* const ay = ax + n;
  float* const cc = ay + n;
  float* const ss = cc + n;
  if (bent) bins.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const float sc = s_[i] * inv_res;
    cc[i] = std::cos(h_[i]) * sc;
    ss[i] = std::sin(h_[i]) * sc;
    ax[i] = static_cast<float>((x_[i] - field_.x0_m) * inv_res);
    ay[i] = static_cast<float>((y_[i] - field_.y0_m) * inv_res);
    if (bent) bins[i] = std::clamp(static_cast<int>(std::lround((b_[i] - b_lo) / b_step)), 0, nb - 1);
  }
  ChamferJob job;
  job.grid = field_.dist_m;
  job.width = field_.width;
  job.height = field_.height;
  job.tau = static_cast<float>(params_.chamfer_tau_m);
  job.win_x = bent ? qxb_.data() : qx;
  job.win_y = bent ? qyb_.data() : qy;
  job.k = k;
  job.n = n;
  job.ax = ax;
  job.ay = ay;
  job.c = cc;
  job.s = ss;
  job.bin = bent ? bins.data() : nullptr;
  RunChamferKernel(job, costs->data());
}

bool RoadMcl::MeasurementUpdate() {
  if (x_.empty()) return false;
  if (window_.dirty()) window_.Rebuild(scale_mean_);
  FarAnchorsRebuild();
  ComputeChamferCosts(&costs_);
  if (!costs_.empty()) best_cost_m_ = *std::min_element(costs_.begin(), costs_.end());
  // log w = -C^2 / (2 sigma_c^2): the window likelihood replaces the previous weight (the
  // trajectory window already carries the history; multiplying overlapping windows would count
  // the same road evidence many times).
  const double inv = 1.0 / (2.0 * params_.chamfer_sigma_m * params_.chamfer_sigma_m);
  log_w_.resize(x_.size());
  for (size_t i = 0; i < x_.size(); ++i) log_w_[i] = -static_cast<double>(costs_[i]) * costs_[i] * inv;
  if (params_.place_evidence_once) {
    // The matches weighed the cloud once (road_mcl_anchors.cpp); the anchors still score the
    // main cloud against the place hypotheses. The matches the cloud did not see stay anchors.
    if (!hyps_.empty()) main_window_score_ = MainScoreWithAnchors();
    AddPlaceCosts(&log_w_, /*skip_weighed=*/true);
  } else {
    AddPlaceCosts(&log_w_);
    if (!hyps_.empty()) main_window_score_ = LogMeanExp(log_w_.data(), log_w_.size());
  }
  if (pending_log_w_.size() == x_.size())
    for (size_t i = 0; i < x_.size(); ++i) log_w_[i] += pending_log_w_[i];
  double lmax = -std::numeric_limits<double>::infinity();
  for (double l : log_w_) if (std::isfinite(l)) lmax = std::max(lmax, l);
  double sum = 0;
  for (size_t i = 0; i < x_.size(); ++i) {
    // NaN particles (never expected) get zero weight.
    const double e = std::isfinite(log_w_[i]) ? std::exp(log_w_[i] - lmax) : 0.0;
    w_[i] = static_cast<float>(e);
    sum += e;
  }
  if (!(sum > 0)) {
    std::fill(w_.begin(), w_.end(), 1.0f / w_.size());
  } else {
    for (float& v : w_) v = static_cast<float>(v / sum);
  }
  ++counters_.measurement_updates;
  ess_ = EffectiveSampleSize(w_);
  bool resampled = false;
  if (ess_ < params_.resample_ess_fraction * x_.size()) {
    ResampleCloud();
    resampled = true;
  } else {
    EstimateScale();
  }
  return resampled;
}

void RoadMcl::ResampleCloud() {
  LowVarianceResample(w_, u01_(rng_), &resample_idx_);
  const size_t n = params_.num_particles < static_cast<int>(x_.size()) ? params_.num_particles : x_.size();
  // After an exhaustive init the set shrinks to the tracking size here.
  std::vector<int>& idx = gather_idx_;
  idx.resize(n);
  for (size_t m = 0; m < n; ++m) idx[m] = resample_idx_[(m * resample_idx_.size()) / n];
  auto gather = [&](std::vector<float>& v) {
    tmp_.resize(n);
    for (size_t m = 0; m < n; ++m) tmp_[m] = v[idx[m]];
    v.swap(tmp_);
  };
  gather(x_); gather(y_); gather(h_); gather(s_); gather(b_);
  w_.assign(n, 1.0f / n);
  pending_log_w_.clear();  // the drawn set now carries that evidence
  ++counters_.resamples;
  EstimateScale();
  RedrawScales();
}

// ---------------------------------------------------------------------------------------------
// Estimate: dominant mode
// ---------------------------------------------------------------------------------------------

void RoadMcl::ComputeEstimate(FilterOutput* out) {
  const size_t n = x_.size();
  out->num_particles = static_cast<int32_t>(n);
  if (n == 0) return;
  // Heaviest bin of (x, y, heading quadrant), then all particles near its centroid with a
  // heading within 45 deg of it: unimodal pieces of a multi-modal cloud (intersections,
  // both driving directions at init).
  const double b = params_.mode_bin_m;
  std::vector<std::pair<int64_t, float>>& bins = bins_;  // member: no allocation in steady state
  bins.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const int64_t bx = static_cast<int64_t>(std::floor(x_[i] / b)) & 0xFFFFFF;
    const int64_t by = static_cast<int64_t>(std::floor(y_[i] / b)) & 0xFFFFFF;
    const int64_t bh = static_cast<int64_t>(std::floor((WrapAngle(h_[i]) + M_PI) / (M_PI / 2))) & 3;
    bins[i] = {(bx << 26) | (by << 2) | bh, w_[i]};
  }
  std::sort(bins.begin(), bins.end());
  int64_t best_key = bins[0].first;
  double best_w = -1, acc = 0;
  for (size_t i = 0; i < n; ++i) {
    acc += bins[i].second;
    if (i + 1 == n || bins[i + 1].first != bins[i].first) {
      if (acc > best_w) { best_w = acc; best_key = bins[i].first; }
      acc = 0;
    }
  }
  // Centroid of the best bin.
  double cx = 0, cy = 0, ch_s = 0, ch_c = 0, cw = 0;
  for (size_t i = 0; i < n; ++i) {
    const int64_t bx = static_cast<int64_t>(std::floor(x_[i] / b)) & 0xFFFFFF;
    const int64_t by = static_cast<int64_t>(std::floor(y_[i] / b)) & 0xFFFFFF;
    const int64_t bh = static_cast<int64_t>(std::floor((WrapAngle(h_[i]) + M_PI) / (M_PI / 2))) & 3;
    if (((bx << 26) | (by << 2) | bh) != best_key) continue;
    cx += w_[i] * x_[i]; cy += w_[i] * y_[i];
    ch_s += w_[i] * std::sin(h_[i]); ch_c += w_[i] * std::cos(h_[i]);
    cw += w_[i];
  }
  if (!(cw > 0)) cw = 1;
  cx /= cw; cy /= cw;
  const double ch = std::atan2(ch_s, ch_c);
  // Mode = particles within mode_radius_m and 45 deg of the centroid; weighted moments.
  const double r2 = params_.mode_radius_m * params_.mode_radius_m;
  double mw = 0, mx = 0, my = 0, ms = 0, mc = 0;
  for (size_t i = 0; i < n; ++i) {
    const double ex = x_[i] - cx, ey = y_[i] - cy;
    if (ex * ex + ey * ey > r2 || std::cos(h_[i] - ch) < M_SQRT1_2) continue;
    mw += w_[i]; mx += w_[i] * x_[i]; my += w_[i] * y_[i];
    ms += w_[i] * std::sin(h_[i]); mc += w_[i] * std::cos(h_[i]);
  }
  if (!(mw > 0)) { mw = cw; mx = cx * cw; my = cy * cw; ms = std::sin(ch); mc = std::cos(ch); }
  mx /= mw; my /= mw;
  const double mh = std::atan2(ms, mc);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const double ex = x_[i] - mx, ey = y_[i] - my;
    if ((x_[i] - cx) * (x_[i] - cx) + (y_[i] - cy) * (y_[i] - cy) > r2 || std::cos(h_[i] - ch) < M_SQRT1_2) continue;
    const Eigen::Vector3d e(ex, ey, WrapAngle(h_[i] - mh));
    cov += w_[i] * e * e.transpose();
  }
  cov /= mw;
  out->x = mx;
  out->y = my;
  out->heading_rad = mh;
  out->cov = cov;
  double total = 0;
  for (float v : w_) total += v;
  out->mode_weight = total > 0 ? mw / total : 0.0;
}

void RoadMcl::GetParticles(size_t max_count, std::vector<ParticlePose>* out) const {
  out->clear();
  const size_t n = x_.size();
  if (n == 0 || max_count == 0) return;
  const size_t m = std::min(max_count, n);
  out->reserve(m);
  for (size_t j = 0; j < m; ++j) {
    const size_t i = (j * n) / m;
    out->push_back({x_[i], y_[i], h_[i], s_[i], w_[i]});
  }
}

// ---------------------------------------------------------------------------------------------
// The per-step loop: input checks, initialisation, state, mutual check
// ---------------------------------------------------------------------------------------------

bool RoadMcl::AcceptVo(const FilterInput& in) {
  if (!in.has_vo) return false;
  const OdometryIncrement& vo = in.vo;
  if (vo.status == OdometryStatus::kLost) {
    ++counters_.vo_lost;
    return false;
  }
  const double step = std::hypot(vo.dx, vo.dy) * (vo.kind == OdometryKind::kMono ? scale_mean_ : 1.0);
  if (!std::isfinite(vo.dx) || !std::isfinite(vo.dy) || !std::isfinite(vo.dheading) || step > params_.max_vo_step_m ||
      std::abs(vo.dheading) > M_PI / 2) {
    ++counters_.vo_rejected;
    return false;
  }
  ++counters_.vo_used;
  if (state_ == FilterState::kNotInitialized) mono_ = vo.kind == OdometryKind::kMono;
  return true;
}

bool RoadMcl::AcceptPlace(const FilterInput& in) {
  if (!in.has_place) return false;
  const PlaceMatch& p = in.place;
  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.heading_rad) || !std::isfinite(p.probability) ||
      !p.confident || p.node_id < 0 || p.probability < params_.min_place_probability) {
    ++counters_.place_rejected;
    return false;
  }
  ++counters_.place_used;
  return true;
}

bool RoadMcl::TryInitialise(const FilterInput& in, bool place_ok, double scale_prior) {
  if (params_.exhaustive_init) {
    if (!mono_) scale_mean_ = 1.0;
    return InitExhaustive(scale_prior) > 0;
  }
  if (!mono_) scale_mean_ = 1.0;
  // A known start pose first, then a confident on-road place match, then a position fix.
  if (in.has_pose_prior && InitFromPose(in.pose_prior, scale_prior)) return true;
  if (place_ok && in.place.on_road) {
    if (field_.Inside(in.place.x, in.place.y)) {
      if (!InitFromPlace(in.place.x, in.place.y, in.place.heading_rad, in.place.heading_known, scale_prior))
        return false;
      AwaitSecondPlace(in.place);
      return true;
    }
    ++counters_.out_of_map;
  }
  return in.has_fix && InitFromFix(in.fix, scale_prior);
}

// Gaussian log-likelihood of each particle's position under the fix, with the fix's larger
// sigma but at least init_sigma_m (a biased receiver), added to the pending log-weights that
// the next measurement update applies.
void RoadMcl::AddFixLikelihood(const PositionFix& fix) {
  if (!std::isfinite(fix.x) || !std::isfinite(fix.y) || !fix.cov.allFinite()) return;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(0.5 * (fix.cov + fix.cov.transpose()));
  const double sigma = std::max(params_.init_sigma_m, std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff())));
  const double inv2s2 = 1.0 / (2.0 * sigma * sigma);
  if (pending_log_w_.size() != x_.size()) pending_log_w_.assign(x_.size(), 0.0);
  for (size_t i = 0; i < x_.size(); ++i) {
    const double dx = x_[i] - fix.x, dy = y_[i] - fix.y;
    pending_log_w_[i] -= (dx * dx + dy * dy) * inv2s2;
  }
  CountFix(fix);
}

// fix_used counts fixes, not their uses: the fix that initialised the filter weighs it too.
void RoadMcl::CountFix(const PositionFix& fix) {
  if (fix.utime == last_fix_utime_) return;
  last_fix_utime_ = fix.utime;
  ++counters_.fix_used;
}

// A GNSS fix: like a place match without a heading, spread by the fix's own uncertainty (its
// larger axis) but never narrower than init_sigma_m, so a fix whose bias exceeds its reported
// sigma still has the truth inside the 3 sigma disc in most cases.
bool RoadMcl::InitFromFix(const PositionFix& fix, double scale_prior) {
  if (!std::isfinite(fix.x) || !std::isfinite(fix.y) || !fix.cov.allFinite() || !field_.Inside(fix.x, fix.y)) {
    ++counters_.out_of_map;
    return false;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(0.5 * (fix.cov + fix.cov.transpose()));
  const double sigma = std::max(params_.init_sigma_m, std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff())));
  if (!InitFromPlace(fix.x, fix.y, 0.0, false, scale_prior, sigma)) return false;
  CountFix(fix);
  return true;
}

void RoadMcl::UpdateState(const FilterOutput& out) {
  const double pos_std = std::sqrt(std::max(0.0, out.cov(0, 0) + out.cov(1, 1)));
  if (!on_road_ || off_map_) {
    state_ = FilterState::kOffRoad;
  } else if (out.mode_weight >= params_.ok_mode_weight && pos_std <= params_.ok_mode_std_m &&
             counters_.measurement_updates > 0 && corroborated_) {
    state_ = FilterState::kOk;
  } else if (state_ != FilterState::kOk) {
    state_ = FilterState::kInitializing;
  }
}

// ok_needs_second_place: after an initialisation from this match, OK waits for another one.
void RoadMcl::AwaitSecondPlace(const PlaceMatch& place) {
  if (!params_.ok_needs_second_place) return;
  corroborated_ = false;
  init_entry_.Set(place);
}

// A confident on-road match at another database entry (node id or position) within
// mutual_check_eps_m of the estimate corroborates the initialisation.
void RoadMcl::ObserveSecondPlace(const PlaceMatch& place, const FilterOutput& est) {
  if (corroborated_ || !place.on_road) return;
  if (init_entry_.Is(place)) return;
  if (std::hypot(place.x - est.x, place.y - est.y) <= params_.mutual_check_eps_m) corroborated_ = true;
}

// window_restart_after_bridge_s: bridged increments are summed; the first measured one after a
// long enough run restarts the window (and with it the off-map test and the hypotheses).
void RoadMcl::RestartWindowAfterBridge(const OdometryIncrement& vo) {
  if (vo.status == OdometryStatus::kDegraded) {
    bridged_s_ += std::max<int64_t>(0, vo.utime - vo.prev_utime) * 1e-6;
    return;
  }
  if (params_.window_restart_after_bridge_s > 0 && bridged_s_ >= params_.window_restart_after_bridge_s) {
    ClearWindow();
    ++window_restarts_;
  }
  bridged_s_ = 0;
}

// fit_lost_quiet_m counts the travel since a place match, a fix or a prior was last used.
void RoadMcl::NoteEvidence(const FilterInput& in, bool place_ok) {
  if (place_ok || in.has_fix || in.has_pose_prior) evidence_travel_m_ = window_.travel_m();
}

// The road fit lost after this step's measurement update: start again from nothing (the
// map-wide search, or the next place match, prior or fix).
void RoadMcl::RestartIfRoadFitLost(FilterOutput* out) {
  if (!out->measurement_applied || !RoadFitLost()) return;
  Reset();
  ++fit_lost_restarts_;
  ++reinit_count_;
  ++counters_.reinits;
  out->state = FilterState::kReinit;
}

// Whether the road fit has been lost: the best window cost of this measurement update and of every
// one over the last fit_lost_travel_m at or above fit_lost_cost_m, and no evidence for
// fit_lost_quiet_m.
bool RoadMcl::RoadFitLost() {
  if (params_.fit_lost_travel_m <= 0) return false;
  if (!(best_cost_m_ >= params_.fit_lost_cost_m)) {
    fit_bad_since_m_ = std::numeric_limits<double>::quiet_NaN();
    return false;
  }
  const double t = window_.travel_m();
  if (std::isnan(fit_bad_since_m_)) fit_bad_since_m_ = t;
  return t - fit_bad_since_m_ >= params_.fit_lost_travel_m && t - evidence_travel_m_ >= params_.fit_lost_quiet_m;
}

void RoadMcl::MutualCheck(const PlaceMatch& place, FilterOutput* out) {
  const double e = std::hypot(place.x - out->x, place.y - out->y);
  if (e <= params_.mutual_check_eps_m) {
    mutual_disagree_ = 0;
  } else {
    const double jump = std::hypot(place.x - disagree_x_, place.y - disagree_y_);
    const bool consistent = mutual_disagree_ > 0 &&
        jump <= (window_.travel_m() - disagree_travel_m_) + params_.mutual_check_consistency_m;
    mutual_disagree_ = consistent ? mutual_disagree_ + 1 : 1;
    disagree_x_ = place.x;
    disagree_y_ = place.y;
    disagree_travel_m_ = window_.travel_m();
  }
  if (mutual_disagree_ < params_.mutual_check_count || !place.on_road || !field_.Inside(place.x, place.y)) return;
  if (!InitFromPlace(place.x, place.y, place.heading_rad, place.heading_known, mono_ ? scale_mean_ : 1.0)) return;
  AwaitSecondPlace(place);
  mutual_disagree_ = 0;
  ++reinit_count_;
  ++counters_.reinits;
  ComputeEstimate(out);
  out->state = FilterState::kReinit;
  state_ = FilterState::kInitializing;
}

// On/off-road from the place label (paper A §2.3), the extra measurement on the current poses
// (paper B's landmarks: pathmap window engine) and the chamfer update (on road only, every
// update_spacing_m).
void RoadMcl::ObserveRoad(const FilterInput& in, bool place_ok, FilterOutput* out) {
  FarAnchorsRecordPath();  // the VO path back to the kept anchors (road_mcl_anchors.cpp)
  // ---- on/off-road from the place label (paper A §2.3) ----
  if (place_ok && params_.off_map_enter_m > 0) {
    ObservePlaceLabel(in.place);  // the off-map mode takes the label (road_mcl_offmap.cpp)
  } else if (place_ok) {
    if (on_road_ && !in.place.on_road) ClearWindow();  // the off-road part is not matched
    on_road_ = in.place.on_road;
    if (on_road_) AddPlaceEvidenceOnce(in.place, AddPlaceAnchor(in.place.x, in.place.y));  // road_mcl_anchors.cpp
  }
  if (place_ok && (!on_road_ || off_map_)) OffRoadPlaceUpdate(in.place);  // road_mcl_offmap.cpp
  // ---- extra measurement on the current poses (paper B's landmarks: pathmap window engine) ----
  if (term_ && !x_.empty()) {
    if (pending_log_w_.size() != x_.size()) pending_log_w_.assign(x_.size(), 0.0);
    term_->AddLogLikelihood(in, x_.data(), y_.data(), h_.data(), x_.size(), pending_log_w_.data());
  }
  // ---- a position fix while the cloud has not converged: weighs the hypotheses (a single fix
  // leaves the driving direction open; the next ones decide it). Once OK the fixes are not used.
  if (in.has_fix && state_ != FilterState::kOk && !x_.empty()) AddFixLikelihood(in.fix);
  // ---- measurement (on road only, every update_spacing_m) ----
  if (on_road_ && window_.since_update_m() >= params_.update_spacing_m && window_.window_m() >= params_.min_window_m) {
    if (!OffMapCheck()) {
      MeasurementUpdate();
      ScoreHypotheses();
      out->measurement_applied = true;
    }
    window_.MarkUpdated();
  }
  if (!on_road_) ClearWindow();
}

// Place injection after the estimate: the copies are judged by the next update, on the whole
// window. Only for a match that disagrees with the estimate (a correct cloud is left alone), and
// (the caller) not on the step that initialised from this very match. With the place hypotheses
// on, a match beyond mutual_check_eps_m starts a hypothesis instead: copies injected there would
// form a mode of the main cloud that a look-alike window can carry for a while.
void RoadMcl::MaybeInjectNearPlace(const PlaceMatch& place, const FilterOutput& out) {
  if (!on_road_ || !place.on_road || off_map_ || x_.empty()) return;
  const double place_e = std::hypot(place.x - out.x, place.y - out.y);
  if (place_e <= params_.place_inject_min_m) return;
  if (params_.hypothesis_particles > 0 && place_e > params_.mutual_check_eps_m) return;
  // Node headings only for a match near the estimate (a correction): beyond mutual_check_eps_m
  // (the place hypotheses off) copies that fit the match's road would let a few aliased matches
  // move the estimate before the mutual check has counted them.
  const bool node_heading = params_.place_inject_node_heading && place.heading_known &&
                            std::isfinite(place.heading_rad) && place_e <= params_.mutual_check_eps_m;
  InjectNearPlace(place.x, place.y, node_heading ? place.heading_rad : std::numeric_limits<double>::quiet_NaN());
}

// The filter's scale, road, resampling and counter fields of a step's output.
void RoadMcl::FillOutput(FilterOutput* out) const {
  out->scale_mean = mono_ ? scale_mean_ : 1.0;
  out->scale_std = scale_std_;
  out->on_road = on_road_;
  out->ess = ess_;
  out->reinit_count = reinit_count_;
  out->num_particles = static_cast<int32_t>(x_.size());
  out->counters = counters_;
}

// The per-step loop (algorithms.md §3.5b, paper A Fig. 1).
FilterOutput RoadMcl::Update(const FilterInput& in) {
  FilterOutput out = last_;
  out.utime = in.utime;
  out.measurement_applied = false;
  ++counters_.steps;
  const bool vo_ok = AcceptVo(in);
  const double dx = vo_ok ? in.vo.dx : 0.0, dy = vo_ok ? in.vo.dy : 0.0, dh = vo_ok ? in.vo.dheading : 0.0;
  const bool place_ok = AcceptPlace(in);
  NoteEvidence(in, place_ok);
  const double scale_prior = in.has_vo ? ScalePrior(in.vo) : params_.mono_scale_prior;

  // ---- NOT_INITIALIZED: wait for a confident on-road place (or initialise exhaustively) ----
  const bool initialised_now = state_ == FilterState::kNotInitialized;
  if (state_ == FilterState::kNotInitialized) {
    if (vo_ok) window_.Append(dx, dy, dh, scale_mean_);
    if (!TryInitialise(in, place_ok, scale_prior)) {
      // Nothing initialised: the map-wide search (road_mcl_global.cpp), once it has started.
      if (GlobalStep(in, vo_ok, scale_prior, &out)) {
        out.scale_mean = mono_ ? scale_mean_ : 1.0;
        out.scale_std = scale_std_;
        out.on_road = on_road_;
        out.reinit_count = reinit_count_;
      } else {
        out.state = FilterState::kNotInitialized;
      }
      out.counters = counters_;
      last_ = out;
      return out;
    }
    GlobalClear();  // a place match, a prior or a fix initialised: the search (if any) ends
  } else if (vo_ok) {
    RestartWindowAfterBridge(in.vo);
    // ---- prediction ----
    const double nf = !on_road_ ? params_.off_road_noise_factor : off_map_ ? params_.off_map_noise_factor : 1.0;
    PredictParticles(dx, dy, dh, in.vo.cov, nf);
    PredictHypotheses(dx, dy, dh, in.vo.cov, nf);
    window_.Append(dx, dy, dh, scale_mean_);
  }

  // The place's road label, unless it is an on-road one far from a cloud that is off the road or
  // the map (road_mcl_offmap.cpp: an aliased match).
  const bool label_ok = place_ok && PlaceLabelTrusted(in.place);
  ObserveRoad(in, label_ok, &out);
  // Particles off the grid (counted, they keep the truncated cost).
  if (!x_.empty() && !field_.Inside(x_[0], y_[0])) ++counters_.out_of_map;

  ComputeEstimate(&out);
  ess_ = EffectiveSampleSize(w_);
  if (label_ok && !initialised_now) MaybeInjectNearPlace(in.place, out);
  if (label_ok && !initialised_now) ObserveSecondPlace(in.place, out);

  UpdateState(out);
  out.state = state_;
  // ---- mutual check: place vs metric estimate (paper A §2.3), or the place hypotheses ----
  if (params_.hypothesis_particles > 0)
    StepHypotheses(in, place_ok && !params_.exhaustive_init, initialised_now, &out);
  else if (place_ok && !params_.exhaustive_init)
    MutualCheck(in.place, &out);

  RestartIfRoadFitLost(&out);
  FillOutput(&out);
  last_ = out;
  return out;
}

}  // namespace maploc::mcl
