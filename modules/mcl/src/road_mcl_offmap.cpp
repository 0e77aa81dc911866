// Off the map: the filter notices on its own that the vehicle drives where the map has no road
// (a road missing from the extract, a car park, a construction site), carries on on VO, and takes
// the road again when it returns, without waiting for a place match to say so (road_mcl.hpp).
//
// The test is on the recent part of the trajectory window, the "tail": every update opportunity
// (update_spacing_m of travel) computes each particle's mean truncated road distance over the
// tail points, T_i = (1/K_t) sum_k min(DT(m_k), tau), with the particle's own heading-rate bend.
//  - On the map, a converged cloud's weighted mean T is the lane offset plus map error (~1-2 m).
//    Past the end of a mapped road the bulk of the cloud, centred on the true pose, has its tail
//    running off the road; only its fringe that lags behind along the road fits. The weighted mean
//    (not the best particle: the lagging fringe would hide the road's end while the updates drag
//    the cloud back along the road) above off_map_enter_m means off the map: no chamfer update (it
//    would drag the cloud onto whatever road lies beside or behind the true path, the capture this
//    mode prevents), diffusion x off_map_noise_factor, and the window keeps growing.
//  - An off-road place label enters the mode too, an on-road one near the estimate ends it.
//  - Back on the map when a share off_map_return_fraction of the particles have T_i <
//    off_map_return_m: the cloud dead-reckoned with the VO is centred near the true road, so a
//    sizeable share of it fits that road, while a road tens of metres beside the path holds only
//    the cloud's fringe. The window then keeps only its last off_map_rejoin_window_m (the off-map
//    points leave the chamfer cost) and the chamfer updates resume.
#include <algorithm>
#include <cmath>
#include <limits>

#include "maploc/mcl/road_mcl.hpp"

namespace maploc::mcl {

void RoadMcl::TailCosts() {
  const size_t n = x_.size(), k = window_.qx().size();
  tail_cost_.resize(n);
  const std::vector<float>& qx = window_.qx();
  const std::vector<float>& qy = window_.qy();
  const std::vector<float>& jx = window_.jx();
  const std::vector<float>& jy = window_.jy();
  const bool bent = jx.size() == k && jy.size() == k && params_.heading_bias_std_rad_per_m > 0;
  // The window's points are ~window_spacing_m apart, the vehicle's own last.
  const size_t kt = std::min(k, static_cast<size_t>(std::ceil(params_.off_map_tail_m / params_.window_spacing_m)) + 1);
  const size_t k0 = k - kt;
  const float tau = static_cast<float>(params_.chamfer_tau_m);
  const double inv_res = 1.0 / field_.resolution_m;
  for (size_t i = 0; i < n; ++i) {
    const double c = std::cos(h_[i]) * s_[i], sn = std::sin(h_[i]) * s_[i];
    const double bi = bent ? b_[i] : 0.0;
    double acc = 0;
    for (size_t j = k0; j < k; ++j) {
      const double px = qx[j] + (bent ? bi * jx[j] : 0.0), py = qy[j] + (bent ? bi * jy[j] : 0.0);
      const double gx = (x_[i] + c * px - sn * py - field_.x0_m) * inv_res;
      const double gy = (y_[i] + sn * px + c * py - field_.y0_m) * inv_res;
      const int ix = static_cast<int>(std::lround(gx)), iy = static_cast<int>(std::lround(gy));
      const bool inside = ix >= 0 && iy >= 0 && ix < field_.width && iy < field_.height;
      acc += inside ? std::min(field_.Cell(ix, iy), tau) : tau;
    }
    tail_cost_[i] = kt > 0 ? static_cast<float>(acc / static_cast<double>(kt)) : 0.0f;
  }
}

// Whether the filter takes a confident place match's road label. While the filter is off the road
// or the map, an on-road match farther than mutual_check_eps_m from the estimate is not taken: the
// cloud dead-reckoned with the VO, and a match that far from it is an aliased one (a look-alike
// place on some mapped road). Taking it would end the off-road mode with a window that does not
// belong to that road, and inject a tight cluster that becomes the spread cloud's mode. The
// filter's mode stays as it is; the mutual check still counts the match.
// The same holds after the filter took the road again until its cloud has converged (state OK).
bool RoadMcl::PlaceLabelTrusted(const PlaceMatch& place) const {
  const bool off = !on_road_ || off_map_ || rejoining_;
  if (!place.on_road || params_.off_map_enter_m <= 0 || !off || x_.empty()) return true;
  return std::hypot(place.x - last_.x, place.y - last_.y) <= params_.mutual_check_eps_m;
}

// With the off-map mode on, it replaces paper A's label-driven off-road mode: an off-road match
// enters it (the window is kept, unlike paper A's, so that the tail test can find the road again
// between sparse matches), an on-road one ends it and anchors the window.
void RoadMcl::ObservePlaceLabel(const PlaceMatch& place) {
  if (!place.on_road) {
    if (!off_map_) ++off_map_entries_;
    off_map_ = true;
    return;
  }
  if (off_map_) LeaveOffMap();
  AddPlaceEvidenceOnce(place, AddPlaceAnchor(place.x, place.y));  // road_mcl_anchors.cpp
}

void RoadMcl::LeaveOffMap() {
  off_map_ = false;
  rejoining_ = true;
  window_.KeepLast(params_.off_map_rejoin_window_m);
}

// Off the road or the map (off_road_place_updates): the road cannot bound the VO drift there, a
// place match can. The match weighs each particle's current pose with the place anchors' robust
// term, log(exp(-d^2 / (2 sp^2)) + f), together with the pending evidence, and the cloud is
// resampled at once (on road the next window update would replace these weights). The same
// database entry again is the same error and is not weighed twice. A match the cloud does not see,
// sum_i w_i exp(-d_i^2 / (2 sp^2)) < f, is left out: an aliased one gives every particle about the
// floor, and resampling on that would only cost diversity.
bool RoadMcl::OffRoadPlaceUpdate(const PlaceMatch& place) {
  if (!params_.off_road_place_updates || params_.place_sigma_m <= 0 || x_.empty()) return false;
  if (last_evidence_.Is(place)) return false;
  last_evidence_.Set(place);
  const size_t n = x_.size();
  const double f = params_.place_outlier_floor;
  log_w_.resize(n);
  double seen = 0;
  for (size_t i = 0; i < n; ++i) {
    log_w_[i] = PlaceGaussian(i, place);
    seen += w_[i] * log_w_[i];
  }
  if (!(seen >= f)) return false;
  const bool pending = pending_log_w_.size() == n;
  double lmax = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i) {
    log_w_[i] = std::log(static_cast<double>(w_[i])) + std::log(log_w_[i] + f) + (pending ? pending_log_w_[i] : 0.0);
    if (std::isfinite(log_w_[i])) lmax = std::max(lmax, log_w_[i]);
  }
  double sum = 0;
  for (size_t i = 0; i < n; ++i) {
    const double e = std::isfinite(log_w_[i]) ? std::exp(log_w_[i] - lmax) : 0.0;
    w_[i] = static_cast<float>(e);
    sum += e;
  }
  for (float& v : w_) v = static_cast<float>(v / sum);
  ResampleCloud();
  return true;
}

bool RoadMcl::OffMapCheck() {
  if (params_.off_map_enter_m <= 0 || x_.empty()) return false;
  if (state_ == FilterState::kOk) rejoining_ = false;
  if (window_.dirty()) window_.Rebuild(scale_mean_);
  TailCosts();
  if (!off_map_) {
    // Only a converged cloud: a spread one (initialising) has most of its tails off the roads.
    if (state_ != FilterState::kOk) return false;
    double sw = 0, sc = 0;
    for (size_t i = 0; i < tail_cost_.size(); ++i) { sw += w_[i]; sc += w_[i] * tail_cost_[i]; }
    if (!(sw > 0) || sc / sw <= params_.off_map_enter_m) return false;
    off_map_ = true;
    ++off_map_entries_;
    return true;
  }
  const float fit = static_cast<float>(params_.off_map_return_m);
  const size_t fitting = static_cast<size_t>(
      std::count_if(tail_cost_.begin(), tail_cost_.end(), [fit](float t) { return t < fit; }));
  if (static_cast<double>(fitting) < params_.off_map_return_fraction * static_cast<double>(tail_cost_.size()))
    return true;
  LeaveOffMap();
  if (window_.dirty()) window_.Rebuild(scale_mean_);
  return false;
}

}  // namespace maploc::mcl
