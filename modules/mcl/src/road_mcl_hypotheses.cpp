// Place hypotheses of the road filter (road_mcl.hpp): a confident place match far from the
// estimate starts a small particle set there instead of re-initialising the filter, and the
// filter switches to it only when the trajectory window and later, independent matches say so.
//
// Why not the mutual check: aliasing comes in runs (the same look-alike place for seconds while
// the vehicle drives on), so "n consecutive consistent far matches" is met by one wrong place
// repeated, and at a sparse rate one wrong match is all the filter sees for a minute. A particle
// is a transform of the whole VO window, so a hypothesis started now already implies the past
// trajectory in the map: it is judged at once by the same window likelihood (chamfer + place
// anchors) as the main cloud, and a wrong one falls behind by the anchors the main cloud explains.
//
// The hypotheses' particles live in their own arrays (hx_ ... hb_, M per hypothesis) and are
// swapped into x_ ... b_ for the loops the main cloud uses (prediction, chamfer and anchor
// costs): an O(1) swap, one code path, no copy and no allocation after the first hypothesis.
#include <algorithm>
#include <cmath>
#include <utility>

#include "maploc/mcl/road_mcl.hpp"
#include "maploc/mcl/sampling.hpp"

namespace maploc::mcl {

void RoadMcl::SwapHypothesisArrays() {
  x_.swap(hx_); y_.swap(hy_); h_.swap(hh_); s_.swap(hs_); b_.swap(hb_);
}

void RoadMcl::ClearHypotheses() {
  hyps_.clear();
  hx_.clear(); hy_.clear(); hh_.clear(); hs_.clear(); hb_.clear();
  switch_to_ = -1;
}

namespace {

// Mean position of particles [b, e) of the arrays.
void Mean(const std::vector<float>& x, const std::vector<float>& y, size_t b, size_t e, double* mx, double* my) {
  double sx = 0, sy = 0;
  for (size_t i = b; i < e; ++i) { sx += x[i]; sy += y[i]; }
  const double n = static_cast<double>(std::max<size_t>(e - b, 1));
  *mx = sx / n;
  *my = sy / n;
}

}  // namespace

void RoadMcl::SpawnHypothesis(const PlaceMatch& place) {
  const size_t m = static_cast<size_t>(params_.hypothesis_particles);
  const size_t cap = static_cast<size_t>(params_.max_hypotheses);
  if (x_.empty() || !CollectPlaceCells(place.x, place.y, params_.init_sigma_m)) return;
  if (hyps_.capacity() < cap) {  // once: the bank's storage for max_hypotheses
    hyps_.reserve(cap);
    for (std::vector<float>* v : {&hx_, &hy_, &hh_, &hs_, &hb_}) v->reserve(cap * m);
    hw_.reserve(m); hcosts_.reserve(cap * m); hlog_w_.reserve(cap * m); hidx_.reserve(m);
  }
  if (hyps_.size() == cap) {  // full: the one furthest behind the main cloud makes room
    size_t worst = 0;
    for (size_t k = 1; k < hyps_.size(); ++k)
      if (hyps_[k].score < hyps_[worst].score) worst = k;
    DropHypothesis(worst);
  }
  const size_t k = hyps_.size();
  hyps_.emplace_back();
  Hypothesis& hyp = hyps_.back();
  hyp.origin_node = place.node_id;
  hyp.start_travel_m = window_.travel_m();
  for (std::vector<float>* v : {&hx_, &hy_, &hh_, &hs_, &hb_}) v->resize((k + 1) * m);
  // Poses drawn like a PR-aided initialisation; scale and heading-rate bias from random main
  // particles (the trajectory shape is the VO's, the same under every hypothesis).
  std::uniform_int_distribution<size_t> pick(0, x_.size() - 1);
  for (size_t j = k * m; j < (k + 1) * m; ++j) {
    const size_t src = pick(rng_);
    hs_[j] = s_[src];
    hb_[j] = b_[src];
    DrawNearPlace(place.heading_rad, place.heading_known, &hx_[j], &hy_[j], &hh_[j]);
  }
  Mean(hx_, hy_, k * m, (k + 1) * m, &hyp.mx, &hyp.my);
}

void RoadMcl::DropHypothesis(size_t k) {
  const size_t m = static_cast<size_t>(params_.hypothesis_particles);
  const size_t last = hyps_.size() - 1;
  if (k != last) {  // the last one moves into the slot
    for (std::vector<float>* v : {&hx_, &hy_, &hh_, &hs_, &hb_})
      std::copy(v->begin() + last * m, v->begin() + (last + 1) * m, v->begin() + k * m);
    hyps_[k] = hyps_[last];
  }
  hyps_.pop_back();
  for (std::vector<float>* v : {&hx_, &hy_, &hh_, &hs_, &hb_}) v->resize(last * m);
}

void RoadMcl::PredictHypotheses(double dx, double dy, double dheading, const Eigen::Matrix3d& cov,
                                double noise_factor) {
  if (hyps_.empty()) return;
  SwapHypothesisArrays();
  PredictParticles(dx, dy, dheading, cov, noise_factor);
  SwapHypothesisArrays();
  const size_t m = static_cast<size_t>(params_.hypothesis_particles);
  for (size_t k = 0; k < hyps_.size(); ++k) Mean(hx_, hy_, k * m, (k + 1) * m, &hyps_[k].mx, &hyps_[k].my);
}

// After the main cloud's measurement update on the same window: each hypothesis' window score
// (log-mean-exp of chamfer + anchor log-likelihoods over its particles, the main cloud's from
// MeasurementUpdate), a resample within each hypothesis, then drop / switch decisions.
void RoadMcl::ScoreHypotheses() {
  if (hyps_.empty()) return;
  const size_t m = static_cast<size_t>(params_.hypothesis_particles);
  SwapHypothesisArrays();
  ComputeChamferCosts(&hcosts_);
  const double inv = 1.0 / (2.0 * params_.chamfer_sigma_m * params_.chamfer_sigma_m);
  hlog_w_.resize(hcosts_.size());
  for (size_t i = 0; i < hcosts_.size(); ++i) hlog_w_[i] = -static_cast<double>(hcosts_[i]) * hcosts_[i] * inv;
  AddPlaceCosts(&hlog_w_);
  SwapHypothesisArrays();
  const double travel = window_.travel_m();
  for (size_t k = 0; k < hyps_.size(); ++k) {
    Hypothesis& hyp = hyps_[k];
    const double* lw = hlog_w_.data() + k * m;
    hyp.score = LogMeanExp(lw, m) - main_window_score_;
    if (hyp.score > params_.hypothesis_switch_margin) {
      if (hyp.lead_since_m < 0) hyp.lead_since_m = travel;
    } else {
      hyp.lead_since_m = -1;
    }
    // Resample within the hypothesis: it concentrates on its best fit near the place.
    hw_.resize(m);
    double lmax = lw[0];
    for (size_t j = 1; j < m; ++j) lmax = std::max(lmax, lw[j]);
    for (size_t j = 0; j < m; ++j) hw_[j] = std::isfinite(lw[j]) ? static_cast<float>(std::exp(lw[j] - lmax)) : 0.0f;
    LowVarianceResample(hw_, u01_(rng_), &hidx_);
    for (std::vector<float>* v : {&hx_, &hy_, &hh_, &hs_, &hb_}) {
      float* base = v->data() + k * m;
      for (size_t j = 0; j < m; ++j) hw_[j] = base[hidx_[j]];
      std::copy(hw_.begin(), hw_.end(), base);
    }
    Mean(hx_, hy_, k * m, (k + 1) * m, &hyp.mx, &hyp.my);
  }
  // Drop the hypotheses far behind or long unsupported; the best one that has led for the span
  // and has independent support is switched to by StepHypotheses.
  for (size_t k = hyps_.size(); k-- > 0;) {
    const Hypothesis& hyp = hyps_[k];
    if (hyp.score < -params_.hypothesis_drop_margin ||
        (hyp.support == 0 && travel - hyp.start_travel_m > params_.hypothesis_max_age_m))
      DropHypothesis(k);
  }
  switch_to_ = -1;
  for (size_t k = 0; k < hyps_.size(); ++k) {
    const Hypothesis& hyp = hyps_[k];
    if (hyp.lead_since_m < 0 || travel - hyp.lead_since_m < params_.hypothesis_switch_m ||
        hyp.support < params_.hypothesis_min_support)
      continue;
    if (switch_to_ < 0 || hyp.score > hyps_[static_cast<size_t>(switch_to_)].score) switch_to_ = static_cast<int>(k);
  }
}

// The main cloud becomes the hypothesis' particles, replicated to num_particles; the window and
// its anchors stay (they are the evidence that chose it). Counted as a re-initialisation.
void RoadMcl::SwitchToHypothesis(size_t k) {
  const size_t m = static_cast<size_t>(params_.hypothesis_particles);
  const size_t n = static_cast<size_t>(params_.num_particles);
  x_.resize(n); y_.resize(n); h_.resize(n); s_.resize(n); b_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const size_t j = k * m + (i * m) / n;
    x_[i] = hx_[j]; y_[i] = hy_[j]; h_[i] = hh_[j]; s_[i] = hs_[j]; b_[i] = hb_[j];
  }
  w_.assign(n, 1.0f / static_cast<float>(n));
  pending_log_w_.clear();
  ClearHypotheses();
  mutual_disagree_ = 0;
  corroborated_ = true;  // its support counted other nodes
  ++reinit_count_;
  ++counters_.reinits;
  state_ = FilterState::kInitializing;
}

// Support and new hypotheses from a confident on-road match (est: the main cloud's estimate).
void RoadMcl::ObservePlaceHypotheses(const PlaceMatch& place, const FilterOutput& est) {
  if (!place.on_road || !field_.Inside(place.x, place.y)) return;
  bool represented = std::hypot(place.x - est.x, place.y - est.y) <= params_.mutual_check_eps_m;
  for (Hypothesis& hyp : hyps_) {
    const double d = std::hypot(place.x - hyp.mx, place.y - hyp.my);
    // Another database node on the hypothesis: independent evidence. The same node again is not
    // (a burst of one look-alike place, or a slow vehicle).
    if (place.node_id != hyp.origin_node && d <= params_.hypothesis_support_m) ++hyp.support;
    represented = represented || d <= params_.mutual_check_eps_m || place.node_id == hyp.origin_node;
  }
  if (!represented) SpawnHypothesis(place);
}

void RoadMcl::StepHypotheses(const FilterInput& in, bool place_ok, bool initialised_now, FilterOutput* out) {
  if (switch_to_ >= 0) {
    SwitchToHypothesis(static_cast<size_t>(switch_to_));
    ComputeEstimate(out);
    out->state = FilterState::kReinit;
  }
  // Not on the step that initialised from this very match.
  if (place_ok && !initialised_now && !x_.empty()) ObservePlaceHypotheses(in.place, *out);
}

}  // namespace maploc::mcl
