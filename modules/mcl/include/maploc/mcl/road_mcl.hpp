#pragma once
// Paper A's road-constrained Monte Carlo localisation (Yang, Jiang, Wang, Ge: "Integrated
// Metric-Topological Localization by Fusing Visual Odometry, Digital Map and Place
// Recognition"), after Jiang et al. RA-L 2017.
//
// A particle is one possible trajectory: a similarity transform (scale s, rotation, translation)
// of the recent VO trajectory window into the map. It is stored anchored at the current vehicle
// pose (x, y, heading in the map, plus s), which is the same transform but rotates about the
// vehicle instead of the far-away odometry origin (well conditioned). Window point k, given in
// the current VO body frame as q_k [VO units], maps to m_k = (x, y) + s R(heading) q_k.
//  - Prediction: each particle extends its trajectory by a sampled VO increment, Y = S X with
//    X ~ N(EX, Sigma_X) (the raw increment and its covariance) and S the particle's scale: GGD
//    (eqs. 6-8) for mono, S fixed near 1 for stereo.
//  - Measurement (every update_spacing_m of travel, on road only): truncated chamfer cost
//    C_i = (1/K) sum_k min(DT(m_k), tau) against the road distance map; log w_i = -C_i^2/(2 sc^2).
//  - Low-variance resampling when ESS < resample_ess_fraction N; the scale mean/variance (GGD)
//    or interval [a, b] (UGD) is re-estimated from the resampled set and a fraction of the
//    particles draw a fresh scale from it ("the estimated scale will be used to generate
//    particles in the next time step").
//  - Initialisation from a confident on-road place match (particles on roads near the place,
//    headings along the road tangent), or exhaustive over the whole map (baseline). Without
//    either, a map-wide search (the global_* parameters, road_mcl_global.cpp) decides the road
//    from the trajectory's shape and hands over to the tracker.
//  - Off-road (place label): VO alone, inflated diffusion. Mutual check: re-initialise after
//    mutual_check_count consecutive confident matches farther than mutual_check_eps_m.
//  - Place updates off the road (an extension, off with off_road_place_updates = false;
//    road_mcl_offmap.cpp): off the road or the map a confident place match weighs the cloud with
//    the place anchors' robust term and the cloud is resampled, so VO drift is bounded between
//    matches where the road cannot bound it.
//  - Off the map (an extension, off with off_map_enter_m = 0; road_mcl_offmap.cpp): the filter
//    itself notices that the vehicle drives where the map has no road, without a place label
//    (sparse place recognition): when the converged cloud cannot put the last off_map_tail_m of
//    its trajectory on a road (weighted mean truncated distance > off_map_enter_m), it carries on like
//    paper A's off-road mode (no chamfer update, diffusion x off_map_noise_factor) and keeps the
//    window growing; it takes the road again when off_map_return_fraction of the particles fit that
//    tail to a road within off_map_return_m, and then matches only the last off_map_rejoin_window_m (the off-map points
//    leave the window). With it on, it also takes the place labels: an off-road match enters the
//    mode (the window is kept, so the road's return is found without waiting for an on-road
//    match), an on-road one near the estimate ends it.
//  - Estimate: weighted mean of the dominant mode (heaviest spatial bin and its neighbourhood).
//  - Place anchors (an extension of paper A, off with place_sigma_m = 0): the confident on-road
//    place matches received while the window was driven are stored with the VO pose at that
//    time. They are part of the trajectory the particle transforms into the map, so the window
//    likelihood also scores how close the particle puts each past pose to its matched place:
//    log w_i = -C_i^2/(2 sc^2) + sum_m log(exp(-d_im^2/(2 sp^2)) + f) (robust to aliasing: a wrong
//    match far from every particle shifts all weights equally). This removes the along-track drift
//    that the road shape cannot observe on long straights.
//  - Long-lived place anchors (an extension, off by default: far_anchors = 0; road_mcl_anchors.cpp):
//    an anchor that leaves the window is kept (the last far_anchors, with its VO pose) and scored
//    in the same robust term with sigmas along and across its chord that grow with the travel
//    beyond the window (the VO's scale and heading drift, see the params), un-bent by the
//    particle's beta like the window, and forgotten when a sigma exceeds far_anchor_max_sigma_m.
//    Measured: it does not help at sparse rates (the cloud already carries the evidence).
//  - Place evidence once (an extension, off with place_evidence_once = false; road_mcl_anchors.cpp):
//    each confident on-road match weighs the cloud once as pending evidence (like a fix) instead
//    of as a window anchor re-scored at every update; the anchors still judge the hypotheses, and
//    a match the cloud does not see stays a window anchor. Off, the window anchors weigh the cloud
//    at every update (and the long-lived anchors with them).
//  - Place hypotheses (an extension, off with hypothesis_particles = 0: the mutual check then
//    re-initialises): a confident on-road match far from the estimate does not move the filter;
//    it starts a small particle set at the place (road_mcl_hypotheses.cpp). A particle already
//    implies its whole window in the map, so the candidate is scored at once on the same window
//    (chamfer + anchors) as the main cloud, propagated with the same VO and resampled within
//    itself. The filter switches to it only when its window score leads the main cloud's by a
//    margin over a travelled span and a later match at another database node lands on it (a
//    burst that repeats one look-alike node is one piece of evidence, not several); a candidate
//    far behind or long unsupported is dropped. At a sparse rate an aliased first match alike:
//    the next correct match starts a candidate that the window and the later matches confirm.
//  - Heading-rate bias (an extension, off with heading_bias_std_rad_per_m = 0): VO heading drifts
//    at a slowly varying rate beta [rad/m] (scenario.hpp's error model; real VO alike), which bends
//    the whole window so no rigid transform fits a straight road. Each particle also carries beta:
//    its prediction turns by dheading - beta * l, and its window is un-bent to first order,
//    q_k(beta) = q_k + beta J_k with J_k = sum_j l_j perp(v_j) over the window segments v_j between
//    point k and the vehicle (l_j: their distance back along the path). Resampling selects beta as
//    it selects the scale.
//  - Stereo scale as an Ornstein-Uhlenbeck process (an extension, off with stereo_scale_corr_m =
//    0: a random walk): each particle's log scale reverts to 0 (a stereo VO is metric) with the
//    VO's scale-error correlation length, so the cloud's scale spread stays at stereo_scale_std
//    where the road shape does not select it (straights), instead of growing with the distance
//    since the last resample; the along-track spread and the mode's wander along it with it.
//    Only while no place anchor is in the window (anchors select the scale all along; there the
//    walk follows the VO's scale error without a pull towards 1).
//  - Far window (an extension, off with window_far_length_m = 0; trajectory_window.hpp): the
//    trajectory beyond window_length_m is kept window_far_length_m longer at a sparser spacing.
#include <cstdint>
#include <random>
#include <string>
#include <limits>
#include <vector>

#include "maploc/common/params.hpp"
#include "maploc/mcl/filter.hpp"
#include "maploc/mcl/road_field.hpp"
#include "maploc/mcl/trajectory_window.hpp"

namespace maploc::mcl {

enum class ScaleModel { kGgd, kUgd };

inline const params::Choices<ScaleModel>& ScaleModelChoices() {
  static const params::Choices<ScaleModel> c = {{"ggd", ScaleModel::kGgd}, {"ugd", ScaleModel::kUgd}};
  return c;
}

struct RoadMclParams {
  int num_particles = 2000;            // particles while tracking and at PR-aided init [-]
  ScaleModel scale_model = ScaleModel::kGgd;  // mono scale model (paper A: GGD; baseline UGD)
  // Trajectory window (algorithms.md §3.5b table).
  // Matched trajectory length [m]. Short enough that the VO's own shape error stays below
  // sigma_c: a heading-rate error of 0.017 deg/m bows a window of length L by ~L^2 w / 8, i.e.
  // 0.4 m at 100 m but 1.5 m at 200 m (the notes' 200 m assume the window is un-bent); long
  // enough to hold a turn of urban blocks (~100 m). Seeds 1-3 of 00/05/07/09: 100 m 1.42 m mean,
  // 130 m 1.45 m, 200 m 1.93 m.
  double window_length_m = 100.0;
  double window_spacing_m = 1.0;       // spacing of matched trajectory points [m]
  // When VO returns after this long of bridged motion (increments with STATUS_DEGRADED: the
  // node's constant-velocity prior over a dropout, vo_bridge.hpp), the window restarts: the
  // guessed stretch has the wrong shape wherever the vehicle turned, and matched against the road
  // it holds the cloud on the road the guess points to (KITTI 07, 5 s camera dropout at 50 % of
  // the bundled 600 frames: without it the cloud ran 10-19 m beside the truth, then 116-178 m off
  // on a branch, for 13 s, with good matches every second). Fault table (KITTI 07, seed 1),
  // recovery after the dropouts at 25 / 50 %: 9.3 / 7.2 s -> 1.5 / 6.8 s. Single LOST frames
  // (0.1-0.3 s bridged) stay below it. 0: never [s].
  double window_restart_after_bridge_s = 2.0;
  int max_window_points = 200;         // cap on K [-]
  double update_spacing_m = 2.0;       // travel between chamfer updates [m]
  double min_window_m = 10.0;          // no chamfer update on a shorter window [m]
  // Chamfer weight.
  double chamfer_tau_m = 15.0;         // truncation of the distance look-up [m]
  // sigma_c: the OSM centre-line is ~1.5 m from the driven lane plus ~0.8 m mean map error (GPS
  // vs OSM, data README: mean 0.8-1.4 m, p95 2-3 m), so the cost of a correct window is ~2 m.
  double chamfer_sigma_m = 2.0;
  // Right-hand traffic: the vehicle drives this far right of the OSM centre-line, so the matched
  // trajectory points are shifted this far to the left of each past pose [m] (0 = off).
  double lane_offset_m = 0.0;         // [m]
  double resample_ess_fraction = 0.5;  // resample when ESS < this * N [-]
  // Motion model (per metre travelled).
  double trans_noise_frac = 0.02;      // std of the increment per unit length if VO gives none [-]
  double lateral_noise_m_per_sqrt_m = 0.05;  // extra lateral diffusion [m / sqrt(m)]
  double heading_noise_rad_per_sqrt_m = 0.0035;  // heading diffusion [rad / sqrt(m)] (0.2 deg)
  // Mono scale random walk: the true scale walks at 0.002 / sqrt(m) and the VO's own OU scale
  // error adds the stereo figure below, 0.0023 / sqrt(m): sqrt(0.002^2 + 0.0023^2) = 0.003.
  // (0.002 alone: the true scale left the GGD 3-sigma interval on 1.6 % of 09's updates.)
  double log_scale_noise_per_sqrt_m = 0.003;     // [1 / sqrt(m)]
  // Stereo scale random walk: the VO scale error is OU with std 2 % and a 150 m correlation
  // (scenario.hpp), i.e. a walk of 0.02 sqrt(2 / 150 m) = 0.0023 / sqrt(m) [1 / sqrt(m)]. Used only
  // with stereo_scale_corr_m = 0 (else the OU process of stereo_scale_std and that length).
  double stereo_log_scale_noise_per_sqrt_m = 0.0023;
  double off_road_noise_factor = 3.0;  // diffusion multiplier while off road [-]
  // Scale.
  double stereo_scale_std = 0.02;      // stereo: s ~ N(1, this^2) (absorbs VO scale bias) [-]
  double mono_scale_prior = 1.0;       // mono prior mean when VO has no ground_scale [m/unit]
  double mono_scale_prior_rel_std = 0.1;  // GGD prior sigma_s / mu_s [-]
  double ugd_low = 0.5, ugd_high = 2.0;   // UGD prior interval, times the prior mean [-]
  double scale_redraw_fraction = 0.2;  // share of particles drawing a fresh scale per resample [-]
  double min_scale_rel_std = 0.005;    // floor of the re-estimated sigma_s / mu_s [-]
  // Initialisation.
  double init_sigma_m = 7.0;           // place position uncertainty [m]
  double init_heading_sigma_rad = 0.087;  // 5 deg
  double init_on_road_cell_factor = 0.75;  // a cell is "on the road" if DT <= this * resolution
  double min_place_probability = 0.0;  // a place match must also be `confident` [-]
  bool exhaustive_init = false;        // baseline: all road positions x headings over the map
  double exhaustive_spacing_m = 4.0;   // position spacing of the exhaustive baseline [m]
  int exhaustive_headings = 16;        // headings per position of the baseline [-]
  // Convergence, mode, mutual check.
  double mode_bin_m = 4.0;             // spatial bin of the mode search [m]
  double mode_radius_m = 10.0;         // particles within this of the heaviest bin form the mode [m]
  double ok_mode_weight = 0.6;         // OK when the mode holds this much weight ... [-]
  double ok_mode_std_m = 6.0;          // ... and its position std is below this [m]
  // After an initialisation from one place match (at start or by the mutual check), OK also needs
  // a second confident on-road match, at another database entry, within mutual_check_eps_m of
  // the estimate: a single match may be aliased, and a cloud drawn at a look-alike place fits its
  // road for a while. sparse_pr.toml seeds 1-3 (108 runs): 19 runs said OK first 134-532 m off
  // (an aliased first match), none with it (worst first OK 6.5 m); rows passing 22 -> 23 of 36;
  // the time to localise grows by about one match interval (0.1 Hz: 1.8-2.8 -> 10.5 s). A
  // switch to a place hypothesis or the map-wide search's hand-over needs none (their support
  // counts other nodes, or the road's shape decided). false: OK from the cloud's shape alone.
  bool ok_needs_second_place = true;
  double mutual_check_eps_m = 25.0;    // epsilon of the mutual check [m]
  int mutual_check_count = 3;          // consecutive disagreeing confident matches [-]
  // The disagreeing matches must also agree with each other: consecutive ones may be apart by
  // at most the distance driven plus this (aliased matches jump around at random) [m].
  double mutual_check_consistency_m = 15.0;
  double max_vo_step_m = 10.0;         // |increment| above this (in metres) is rejected [m]
  // Heading-rate bias per particle, an Ornstein-Uhlenbeck process over distance like the VO's
  // (scenario.hpp: std 1.7 x 0.01 deg/m, 100 m correlation): stationary std (0 = off) and
  // correlation length. The mean reversion keeps the particles' biases plausible on long drives.
  double heading_bias_std_rad_per_m = 3.0e-4;        // [rad / m]
  double heading_bias_corr_m = 100.0;                // [m]
  // Place anchors in the window likelihood (0 = off, pure paper A). sigma: the position error of
  // a correct match (database spacing 5 m -> uniform +-2.5 m, std 1.44 m, plus DGPS ~1 m of the
  // database nodes: ~1.8 m; taken 1.7x wider for matches recorded off the lane) [m].
  double place_sigma_m = 3.0;
  double place_outlier_floor = 0.05;   // f in log(exp(-d^2/2s^2) + f): aliased-match floor [-]
  int max_place_anchors = 64;          // cap of anchors kept in the window [-]
  // Travel between kept anchors: matches of a standing or slow vehicle repeat the same database
  // node (fully correlated errors); one per database spacing keeps them independent [m].
  // 15 m: about one match per second at urban speed, three database nodes apart.
  double place_anchor_spacing_m = 15.0;
  // Place injection (an extension, 0 = off): a confident on-road place match replaces this
  // share of the particles (random slots) by copies of random particles moved to the matched
  // place +- place_inject_sigma_m. A copy keeps the trajectory shape (heading, scale, bias), so
  // the next update judges it on the whole window and anchors: it survives only if the cloud
  // was off by a translation (the failure after an aliased first match: the cloud converged a
  // few metres off before the anchors accumulated, and nothing was left near the truth).
  double place_inject_fraction = 0.05;  // [0, 0.5]
  double place_inject_sigma_m = 3.0;    // [m]
  // The copies take the matched node's heading (in the copied particle's driving direction, +-
  // init_heading_sigma_rad) instead of the copied particle's, when the match has one and lies
  // within mutual_check_eps_m of the estimate (beyond it the mutual check decides): after a
  // camera dropout the whole cloud can head 30-40 degrees off the road it should be on (KITTI 07,
  // 5 s dropout at an intersection), and copies with that heading leave the match's
  // neighbourhood before the next match weighs them. Fault table (seed 1): recovery after the
  // dropout at 50 % 6.8 -> 1.4 s. sparse_pr.toml seeds 1-3: rows passing 23 -> 26 of 36, every
  // 0.2 Hz run within 10 m max (modules/mcl/README.md). false: the source particle's heading.
  bool place_inject_node_heading = true;
  // Only matches farther than this from the estimate inject [m]. 0: every match. Measured: 6 m
  // (2 place_sigma_m) left a paper B run stuck 5.5 m off after wrong first associations for 16 s
  // (00 seed 2, simulated features) and was no better on 52 paper A runs (means within 0.03 m).
  double place_inject_min_m = 0.0;
  // ---- Map-only global localisation (road_mcl_global.cpp) ----
  // Without a place match, a pose prior or a fix the filter searches the whole map: once the
  // window spans global_start_m, hypotheses on every road cell (global_spacing_m grid) with both
  // road directions x global_headings headings, each a rigid transform of the odometry frame
  // into the map (no per-step prediction), are scored by the chamfer cost of a subsampled window.
  // Resampling (ESS) sizes the cloud by KLD sampling (Fox 2003, algorithms.md §7) over
  // (x, y, heading) bins, clamped to [global_min_particles, global_max_particles]; the copies are
  // jittered about their current pose. The state stays INITIALIZING until one mode holds
  // global_ok_mode_weight of the weight; then the cloud is handed over to the tracking filter
  // (num_particles) and the state is OK. A place match, a prior or a fix before that initialises
  // as without the search.
  bool global_init = true;              // search the map when nothing else initialises [-]
  double global_start_m = 20.0;         // window length at which the search starts [m]
  // The search's own trajectory window: longer than the tracker's (more turns decide sooner; a
  // heading-rate error of 0.0075 deg/m bows 250 m by ~1 m, half sigma_c) [m].
  double global_window_length_m = 100.0;
  double global_spacing_m = 2.0;        // position spacing of the initial hypotheses [m]
  double global_grid_m = 2.0;           // cell of the distance map the search reads (coarser: in cache) [m]
  int global_headings = 3;              // headings per road direction, spaced global_heading_step_rad [-]
  double global_heading_step_rad = 0.05;  // [rad] (2.9 deg)
  int global_window_points = 32;        // window points of the search's chamfer cost [-]
  int global_min_particles = 20000;     // KLD clamp, low [-]
  int global_max_particles = 60000;     // KLD clamp, high: bounds the step time [-]
  double global_kld_epsilon = 0.05;     // KLD bound on the K-L divergence [-]
  double global_kld_z = 2.33;           // KLD: upper 1 - delta quantile of N(0, 1) (delta = 0.01) [-]
  double global_bin_m = 4.0;            // KLD bin size in x and y [m]
  int global_bin_headings = 16;         // KLD bins over the heading circle [-]
  // Resample the search when ESS < this * N [-]. 1: at every update (the weights are replaced by
  // each window's likelihood as in tracking, so evidence piles up only through resampling; at 0.5
  // two modes at a 2:1 likelihood ratio never resample and the search never decides).
  double global_resample_ess_fraction = 1.0;
  double global_jitter_m = 0.5;         // std of the position jitter of a resampled copy [m]
  double global_jitter_rad = 0.01;      // std of its heading jitter [rad]
  double global_ok_mode_weight = 0.95;  // the search decides when one mode holds this much weight [-]
  // sigma_c of the search's window likelihood [m]. Sharper than the tracker's 2 m: every update
  // multiplies the window likelihood into the resampled cloud, so sigma sets how fast a mode that
  // fits better gains weight, and the search is information-limited (a look-alike corner 100-500 m
  // away fits until a turn tells them apart). Map-only, seeds 1-3 of 00 05 07 09: 2.0 median time
  // to localise 36.7 s; 1.5 32.6 s, every OK on the right road; 1.25 and 1.0 lost the truth and
  // said OK on a wrong road (00 seed 3; 05 seed 1).
  double global_chamfer_sigma_m = 1.5;
  // ---- Off the map (road_mcl_offmap.cpp) ----
  // Enter when the converged cloud's weighted mean truncated road distance over the tail exceeds
  // this [m] (0 = off). On the map a correct tail costs ~1-2 m (sigma_c covers the lane and map
  // error); a tail that leaves the road's end costs x^2 / (2 L) after x metres, so 4 m is reached
  // ~15 m after the mapped road ends for a 30 m tail. Off by default: with 4 m on, full maps at
  // 1 Hz are unchanged (12 runs within 0.01 m), but with sparse aliased matches or none a drifted
  // cloud takes a road's end for the map's (sparse_pr.toml: 05 at 0.1-0.2 Hz, 30 % aliasing, never
  // localized; map_only.toml 00 seed 3 max 75.6 m; modules/mcl/README.md). tools/sweep/unmap.toml
  // runs it with 4.
  double off_map_enter_m = 0.0;
  double off_map_tail_m = 30.0;          // recent trajectory tested [m]
  double off_map_return_m = 2.5;         // a particle's tail fits a road within this ... [m]
  // ... and back on the map when this share of the particles fit: a cloud that dead-reckoned
  // with the VO is centred on the true road, a parallel road tens of metres away holds a few
  // percent of it [-].
  double off_map_return_fraction = 0.1;
  // Back on the map, the window keeps only this much of the tail [m]: when the fringe of the cloud
  // that runs ahead fits first, the true tail still begins off the map, and matching all of it
  // pulls the cloud ahead along the road (the mirror of the drag at the road's end).
  double off_map_rejoin_window_m = 10.0;
  // Diffusion multiplier while off the map [-]: the prediction's own noise and heading-rate bias
  // already cover the VO's drift; inflating it (1.5, 3) spread the cloud wider than the drift and
  // made its mode jump (seed 1 of 00, 05, 07 with cut stretches, 1 and 0.1 Hz: 1.0 best).
  double off_map_noise_factor = 1.0;
  // Off the road or the map (a place label, or the off-map test), a confident match weighs the
  // cloud, log(exp(-d^2 / (2 place_sigma_m^2)) + place_outlier_floor), and the cloud is resampled;
  // a match the cloud does not see (weighted likelihood below the floor: aliased, or the cloud
  // drifted away) is left out. Paper A runs on VO alone there, and its drift grows unchecked: 300 m
  // unmapped on 00 drifted 15-21 m at 1 Hz place recognition (tools/sweep/unmap.toml).
  bool off_road_place_updates = true;
  // ---- Road fit lost: the map-wide search again (augmented-MCL recovery, algorithms.md §7) ----
  // Without place matches nothing else can undo a wrong decision: a cloud handed over on a
  // look-alike road follows the VO beside the roads and keeps reporting OK. When even the best
  // particle's window lies fit_lost_cost_m or more from the roads (its mean truncated chamfer
  // distance) at every update over fit_lost_travel_m of driving, and no place match or fix has
  // been used for fit_lost_quiet_m of travel, the filter starts again from nothing: state REINIT
  // (counted in reinits), then the map-wide search (global_init) or the next place match, prior
  // or fix. KITTI 00 seed 2 without place recognition, VO error 1 % / 0.004 deg/m
  // (tools/sweep/vo_quality.toml): the search decided on a road 513 m off, and the best window
  // cost stayed 4-15 m (mean 8.9 m) for the remaining 420 s in state OK; on seeds 1 and 3 (right
  // road) it never exceeded 0.78 m. With place matches or fixes in use the mutual check, the place
  // hypotheses and the off-map mode handle a bad fit (an unmapped stretch, a road left out of the
  // extract), so the quiet distance keeps this out of their way. 0 travel = off [m].
  double fit_lost_cost_m = 4.0;
  double fit_lost_travel_m = 50.0;
  double fit_lost_quiet_m = 300.0;
  // ---- Place hypotheses (road_mcl_hypotheses.cpp) ----
  // Particles per candidate (0 = off: the mutual check re-initialises at the place instead).
  // 200: ~10 % of the main cloud's chamfer work per candidate; a candidate only needs to find
  // the best fit of its window near one place.
  int hypothesis_particles = 200;      // [-]
  int max_hypotheses = 4;              // candidates alive at once [-]
  // Lead of the candidate's window log-likelihood (log-mean-exp over its particles) over the
  // main cloud's needed to count towards a switch: one place anchor explained that the other
  // misses is log((1 + f) / f) = 3.0 at f = 0.05 [-].
  double hypothesis_switch_margin = 3.0;
  double hypothesis_switch_m = 30.0;   // travel over which the lead must hold [m]
  // A candidate this far behind the main cloud is dropped: about three anchors it misses that
  // the main cloud explains [-].
  double hypothesis_drop_margin = 10.0;
  // A later match at another database node within this of the candidate's mean supports it
  // (aliased matches fall >= 50 m from the truth in the scenario, a correct one within ~5 m) [m].
  double hypothesis_support_m = 15.0;
  int hypothesis_min_support = 1;      // supporting matches needed to switch [-]
  // A candidate without support after this much travel is dropped. At 0.1 Hz and 11 m/s (09)
  // matches come 110 m apart; with 30 % aliasing the next correct one after the candidate's is
  // often two or three matches later: 250 m dropped the candidate before it (09 seed 3 never
  // localized); 500 m outlasts three spacings and a window length [m].
  double hypothesis_max_age_m = 500.0;
  // ---- Long-lived place anchors (road_mcl_anchors.cpp) ----
  // Place anchors that left the window stay in the likelihood with variances that grow with the
  // travel D beyond the window (the VO drift that the window's fit does not absorb), along the
  // anchor's chord and across it, until either sigma exceeds far_anchor_max_sigma_m:
  //  - along: place_sigma^2 + the integrated OU scale error (std sigma_s, correlation c_s;
  //    scenario.hpp: 2.5 % x 0.8 = 2 %, 150 m), 2 sigma_s^2 c_s^2 (D/c_s - 1 + exp(-D/c_s)):
  //    1.8 m at 100 m, 3.3 m at 200 m; mono: the GGD's log-scale walk, log_scale_noise^2 D^3 / 3;
  //  - across: place_sigma^2 + Var x(D), x = int_0^D theta the lateral offset, theta = int beta +
  //    white the heading error, beta the heading-rate bias OU (heading_bias_std / corr: 0.017
  //    deg/m, 100 m), white far_anchor_heading_noise (scenario.hpp: 0.02 deg / sqrt(m));
  //    propagated as a linear SDE at construction: 1.3 m at 100 m, 4.8 m at 200 m, 9.7 m at 300 m.
  //  The across sigma reaches 10 m ~300 m beyond the window: the anchor is forgotten there.
  // Off by default: it made the 0.1 / 0.2 Hz rows worse (modules/mcl/README.md; the cloud already
  // carries a match's evidence once its anchor left the window).
  int far_anchors = 0;                        // anchors kept beyond the window (0 = off) [-]
  double far_anchor_max_sigma_m = 10.0;       // forgotten when s_m exceeds this [m]
  double far_anchor_scale_std = 0.02;         // sigma_s: VO scale error, OU std [-]
  double far_anchor_scale_corr_m = 150.0;     // c_s: its correlation length [m]
  double far_anchor_heading_noise_rad_per_sqrt_m = 3.5e-4;  // white VO heading noise [rad / sqrt(m)]
  double far_anchor_path_spacing_m = 5.0;     // spacing of the VO path kept for their bend [m]
  // Place evidence once (false: the window anchors weigh the cloud at every update). A confident
  // on-road match weighs the main cloud once, at the particles' current poses, with the anchor's
  // robust term, as pending evidence that stays in the weights until a resample draws from it (as
  // a position fix does). The same database entry again, node id and position, is the same error
  // (a standing or slow vehicle, an aliasing burst repeating one node) and is not weighed again;
  // a match at another node or another position is new evidence. The window anchors then score
  // only the main cloud against the place hypotheses, and the long-lived anchors (far_anchors)
  // weigh only the hypotheses: that extension needs false. Scored at every update, an anchor
  // re-selects the cloud at each resample while it is in the window: the cloud collapses onto
  // that match's own error (a database node, +-2.5 m along the road) and forgets what the earlier
  // matches and the VO told it; weighed once, each match is fused with the cloud's prior.
  // Measured (modules/mcl/README.md, "Place evidence once"): the default setting's mean is a
  // quarter to a third lower (seed 1: 00 0.87, 05 1.12, 07 0.89, 09 1.06 m against 1.32, 1.40,
  // 1.36, 1.36 with false).
  bool place_evidence_once = true;
  // With place_evidence_once: a match the cloud does not see (sum_i w_i exp(-d_i^2 / (2 sigma^2))
  // below the floor f: every particle farther than sigma sqrt(2 ln(1 / f)), 7.3 m, from it, as
  // after a kidnapping or a long drift) stays a window anchor, re-scored at every update until the
  // cloud reaches it or it leaves the window; weighed once it would give every particle the floor
  // and be lost. An aliased match far from the cloud scores it alike as a window anchor, as
  // without place_evidence_once. false: every match is weighed once.
  bool place_once_unseen_as_anchor = true;
  // Across the road (the database node's heading; the particle's when the match has none), the
  // place term of a match weighed at the current pose (place evidence once, the off-road place
  // updates) uses this sigma; along it, place_sigma_m [m]. A database node's error is
  // anisotropic: along the road the node spacing adds to the geo-tag's error (the scenario: nodes
  // every 5 m, 1 m DGPS noise: along sqrt(5^2 / 12 + 1) = 1.7 m, across 1 m). Equal to
  // place_sigma_m (the default): the isotropic term. 1.5 m narrows the sparse rows a little
  // (sparse_pr.toml seeds 2-3, mean of the runs' means: 1 Hz 1.086 -> 1.031, 0.2 Hz 1.627 ->
  // 1.527, 0.1 Hz 2.056 -> 2.033 m) but a cloud 10 m beside its road after a camera dropout then
  // sees only the floor of the matches beside it: the fault table's 5 s dropout at 50 % of KITTI
  // 07 did not recover (modules/mcl/README.md).
  double place_cross_sigma_m = 3.0;
  // ---- Tracking accuracy without place matches: far window, stereo scale OU ----
  // Far window (0 = off): beyond window_length_m the trajectory points are kept this much longer,
  // thinned to one per window_far_spacing_m, so turns further back still fix the scale and the
  // along-track position on the straights after them; the sparser points weigh that older,
  // more drifted part less in the mean chamfer cost [m].
  double window_far_length_m = 0.0;
  double window_far_spacing_m = 5.0;   // spacing of the far window's points [m]
  // Stereo scale as an OU process about 1, the form of the VO's own scale error (scenario.hpp:
  // std 2 %, 150 m correlation), instead of a random walk (0 = the random walk of
  // stereo_log_scale_noise_per_sqrt_m), while no place anchor is in the window: each particle's
  // log scale reverts to 0 with this correlation length, stationary std stereo_scale_std. The
  // random walk let the cloud's scale spread grow without bound between resamples (00, ORB
  // odometry: 5 % after 3 km, +-15 m along-track on the 300 m straight, over which the mode
  // wandered 17 m). No place recognition, exact start, seeds 1-3: S-PTAM / ORB 00 2.23 / 2.05 m
  // mean (walk) -> 1.76 / 1.48 (150 m) -> 1.80 / 1.46 (300 m); simulated VO 00 05 07 09: 2.89 ->
  // 2.85 -> 2.77 m. With anchors in the window the OU cost the default setting (1 Hz) 1.29 ->
  // 1.31 m (seeds 1-3) and 07 at 0.1-0.2 Hz up to 0.7 m (its pull towards 1 against the scale
  // the anchors select): there the walk stays, and the default setting is unchanged. Reverting
  // about the cloud's own scale mean instead of 1 lost most of the gain (2.08 / 1.71 m) [m].
  double stereo_scale_corr_m = 300.0;
  uint64_t seed = 1;

  template <typename A>
  void Serialize(A* a);
  template <typename A>
  void SerializeSearchAndOffMap(A* a);  // the map-wide search's and the off-map test's keys
  /// paper_a: paper A's filter with this project's extensions off (place anchors, heading-rate
  /// bias, place injection); the window and noise settings stay (modules/mcl/README.md).
  static std::vector<params::Preset<RoadMclParams>> Presets();
  /// Ranges (Serialize, params::Check) and the cross-field conditions; false with the first
  /// violation in *error.
  bool Validate(std::string* error) const;
};

template <typename A>
void RoadMclParams::Serialize(A* a) {
  using namespace params;
  a->Visit("num_particles", &num_particles, "-", "particles while tracking and at PR-aided init", Between(10, 1e6));
  a->VisitEnum("scale_model", &scale_model, ScaleModelChoices(), "mono scale model (paper A: ggd; baseline ugd)");
  a->Visit("window_length_m", &window_length_m, "m", "matched trajectory length", Positive());
  a->Visit("window_restart_after_bridge_s", &window_restart_after_bridge_s, "s",
           "VO back after this long of bridged motion: the window restarts (0: never)", NonNegative());
  a->Visit("window_spacing_m", &window_spacing_m, "m", "spacing of matched trajectory points", Positive());
  a->Visit("max_window_points", &max_window_points, "-", "cap on the window's points K", AtLeast(2));
  a->Visit("update_spacing_m", &update_spacing_m, "m", "travel between chamfer updates", Positive());
  a->Visit("min_window_m", &min_window_m, "m", "no chamfer update on a shorter window", NonNegative());
  a->Visit("chamfer_tau_m", &chamfer_tau_m, "m", "truncation of the distance look-up", Positive());
  a->Visit("chamfer_sigma_m", &chamfer_sigma_m, "m", "sigma_c of the window likelihood exp(-C^2 / 2 sigma_c^2)", Positive());
  a->Visit("lane_offset_m", &lane_offset_m, "m", "window points shifted this far left of each past pose (0 = off)");
  a->Visit("resample_ess_fraction", &resample_ess_fraction, "-", "resample when ESS < this * N", Range{0.0, 1.0, true, false});
  a->Visit("trans_noise_frac", &trans_noise_frac, "-", "std of the increment per unit length if VO gives none", NonNegative());
  a->Visit("lateral_noise_m_per_sqrt_m", &lateral_noise_m_per_sqrt_m, "m/sqrt(m)", "extra lateral diffusion", NonNegative());
  a->Visit("heading_noise_rad_per_sqrt_m", &heading_noise_rad_per_sqrt_m, "rad/sqrt(m)", "heading diffusion", NonNegative());
  a->Visit("log_scale_noise_per_sqrt_m", &log_scale_noise_per_sqrt_m, "1/sqrt(m)", "mono log-scale random walk", NonNegative());
  a->Visit("stereo_log_scale_noise_per_sqrt_m", &stereo_log_scale_noise_per_sqrt_m, "1/sqrt(m)",
           "stereo log-scale random walk (VO scale drift)", NonNegative());
  a->Visit("off_road_noise_factor", &off_road_noise_factor, "-", "diffusion multiplier while off road", NonNegative());
  a->Visit("stereo_scale_std", &stereo_scale_std, "-", "stereo: s ~ N(1, this^2)", NonNegative());
  a->Visit("mono_scale_prior", &mono_scale_prior, "m/unit", "mono prior mean when VO has no ground_scale", Positive());
  a->Visit("mono_scale_prior_rel_std", &mono_scale_prior_rel_std, "-", "GGD prior sigma_s / mu_s", NonNegative());
  a->Visit("ugd_low", &ugd_low, "-", "UGD prior interval low end, times the prior mean", Positive());
  a->Visit("ugd_high", &ugd_high, "-", "UGD prior interval high end, times the prior mean (> ugd_low)", Positive());
  a->Visit("scale_redraw_fraction", &scale_redraw_fraction, "-", "share of particles drawing a fresh scale per resample", Fraction());
  a->Visit("min_scale_rel_std", &min_scale_rel_std, "-", "floor of the re-estimated sigma_s / mu_s", NonNegative());
  a->Visit("init_sigma_m", &init_sigma_m, "m", "place position uncertainty at initialisation", Positive());
  a->Visit("init_heading_sigma_rad", &init_heading_sigma_rad, "rad", "heading spread about the road tangent", NonNegative());
  a->Visit("init_on_road_cell_factor", &init_on_road_cell_factor, "-", "a cell is on the road if DT <= this * resolution", NonNegative());
  a->Visit("min_place_probability", &min_place_probability, "-", "a confident place match must also reach this", Fraction());
  a->Visit("exhaustive_init", &exhaustive_init, "-", "baseline: all road positions x headings over the map");
  a->Visit("exhaustive_spacing_m", &exhaustive_spacing_m, "m", "position spacing of the exhaustive baseline", Positive());
  a->Visit("exhaustive_headings", &exhaustive_headings, "-", "headings per position of the baseline", AtLeast(1));
  a->Visit("mode_bin_m", &mode_bin_m, "m", "spatial bin of the mode search", Positive());
  a->Visit("mode_radius_m", &mode_radius_m, "m", "particles within this of the heaviest bin form the mode", Positive());
  a->Visit("ok_mode_weight", &ok_mode_weight, "-", "OK when the mode holds this much weight ...", Fraction());
  a->Visit("ok_mode_std_m", &ok_mode_std_m, "m", "... and its position std is below this", Positive());
  a->Visit("ok_needs_second_place", &ok_needs_second_place, "-",
           "after an init from one place match, OK needs a second one at another node near the estimate");
  a->Visit("mutual_check_eps_m", &mutual_check_eps_m, "m", "epsilon of the mutual check", Positive());
  a->Visit("mutual_check_count", &mutual_check_count, "-", "consecutive disagreeing confident matches", AtLeast(1));
  a->Visit("mutual_check_consistency_m", &mutual_check_consistency_m, "m",
           "disagreeing matches may be apart by the distance driven plus this", NonNegative());
  a->Visit("max_vo_step_m", &max_vo_step_m, "m", "|increment| above this is rejected", Positive());
  a->Visit("heading_bias_std_rad_per_m", &heading_bias_std_rad_per_m, "rad/m",
           "stationary std of the per-particle heading-rate bias (0 = off)", NonNegative());
  a->Visit("heading_bias_corr_m", &heading_bias_corr_m, "m", "correlation length of the heading-rate bias", Positive());
  a->Visit("place_sigma_m", &place_sigma_m, "m", "place anchors in the window likelihood: std of a match (0 = off)", NonNegative());
  a->Visit("place_outlier_floor", &place_outlier_floor, "-", "f in log(exp(-d^2/2s^2) + f): aliased-match floor", Positive());
  a->Visit("max_place_anchors", &max_place_anchors, "-", "cap of anchors kept in the window", AtLeast(1));
  a->Visit("place_anchor_spacing_m", &place_anchor_spacing_m, "m", "travel between kept anchors", NonNegative());
  a->Visit("place_inject_fraction", &place_inject_fraction, "-", "share of particles moved to a place match (0 = off)", Between(0.0, 0.5));
  a->Visit("place_inject_sigma_m", &place_inject_sigma_m, "m", "spread of the injected particles about the match", Positive());
  a->Visit("place_inject_node_heading", &place_inject_node_heading, "-",
           "injected copies take the matched node's heading instead of their source particle's");
  a->Visit("place_inject_min_m", &place_inject_min_m, "m", "only matches farther than this from the estimate inject", NonNegative());
  SerializeSearchAndOffMap(a);
  a->Visit("hypothesis_particles", &hypothesis_particles, "-",
           "particles per place hypothesis (0 = off: the mutual check re-initialises)", Between(0, 1e5));
  a->Visit("max_hypotheses", &max_hypotheses, "-", "place hypotheses alive at once", Between(1, 64));
  a->Visit("hypothesis_switch_margin", &hypothesis_switch_margin, "-",
           "window log-likelihood lead of a hypothesis over the main cloud that counts towards a switch", NonNegative());
  a->Visit("hypothesis_switch_m", &hypothesis_switch_m, "m", "travel over which the lead must hold", NonNegative());
  a->Visit("hypothesis_drop_margin", &hypothesis_drop_margin, "-",
           "a hypothesis this far behind the main cloud is dropped", Positive());
  a->Visit("hypothesis_support_m", &hypothesis_support_m, "m",
           "a later match at another node within this of a hypothesis supports it", Positive());
  a->Visit("hypothesis_min_support", &hypothesis_min_support, "-", "supporting matches needed to switch", AtLeast(0));
  a->Visit("hypothesis_max_age_m", &hypothesis_max_age_m, "m", "an unsupported hypothesis is dropped after this travel", Positive());
  a->Visit("far_anchors", &far_anchors, "-", "place anchors kept after they leave the window (0 = off)", Between(0, 256));
  a->Visit("far_anchor_max_sigma_m", &far_anchor_max_sigma_m, "m", "a kept anchor is forgotten when its sigma exceeds this",
           Positive());
  a->Visit("far_anchor_scale_std", &far_anchor_scale_std, "-", "VO scale error std (OU) for a kept anchor's sigma",
           NonNegative());
  a->Visit("far_anchor_scale_corr_m", &far_anchor_scale_corr_m, "m", "correlation length of that scale error", Positive());
  a->Visit("far_anchor_heading_noise_rad_per_sqrt_m", &far_anchor_heading_noise_rad_per_sqrt_m, "rad/sqrt(m)",
           "white VO heading noise for a kept anchor's sigma", NonNegative());
  a->Visit("far_anchor_path_spacing_m", &far_anchor_path_spacing_m, "m", "spacing of the VO path kept for their bend",
           Positive());
  a->Visit("place_evidence_once", &place_evidence_once, "-",
           "a place match weighs the cloud once (pending evidence) instead of at every window update");
  a->Visit("place_cross_sigma_m", &place_cross_sigma_m, "m",
           "place term across the heading for matches weighed at the current pose", Positive());
  a->Visit("place_once_unseen_as_anchor", &place_once_unseen_as_anchor, "-",
           "with place_evidence_once: a match the cloud does not see stays a window anchor");
  a->Visit("window_far_length_m", &window_far_length_m, "m",
           "trajectory kept beyond window_length_m, thinned to window_far_spacing_m (0 = off)", NonNegative());
  a->Visit("window_far_spacing_m", &window_far_spacing_m, "m", "spacing of the far window's points", Positive());
  a->Visit("stereo_scale_corr_m", &stereo_scale_corr_m, "m",
           "stereo scale: OU correlation length about 1, stationary std stereo_scale_std (0 = random walk)", NonNegative());
  a->Visit("seed", &seed, "-", "random generator seed (lockstep replays are bit-identical)");
}

template <typename A>
void RoadMclParams::SerializeSearchAndOffMap(A* a) {
  using namespace params;
  a->Visit("global_init", &global_init, "-", "search the whole map when no place match, prior or fix initialises");
  a->Visit("global_start_m", &global_start_m, "m", "window length at which the map-wide search starts", Positive());
  a->Visit("global_window_length_m", &global_window_length_m, "m", "trajectory window of the search", Positive());
  a->Visit("global_spacing_m", &global_spacing_m, "m", "position spacing of the search's initial hypotheses", Positive());
  a->Visit("global_grid_m", &global_grid_m, "m", "cell of the distance map the search reads", Positive());
  a->Visit("global_headings", &global_headings, "-", "headings per road direction in the search", Between(1, 15));
  a->Visit("global_heading_step_rad", &global_heading_step_rad, "rad", "spacing of those headings", NonNegative());
  a->Visit("global_window_points", &global_window_points, "-", "window points of the search's chamfer cost", AtLeast(2));
  a->Visit("global_min_particles", &global_min_particles, "-", "KLD sampling: fewest hypotheses while searching", AtLeast(10));
  a->Visit("global_max_particles", &global_max_particles, "-", "KLD sampling: most hypotheses while searching", Between(10, 1e7));
  a->Visit("global_kld_epsilon", &global_kld_epsilon, "-", "KLD sampling: bound on the K-L divergence", Range{0.0, 1.0, true, true});
  a->Visit("global_kld_z", &global_kld_z, "-", "KLD sampling: upper quantile of N(0, 1)", Positive());
  a->Visit("global_bin_m", &global_bin_m, "m", "KLD sampling: bin size in x and y", Positive());
  a->Visit("global_bin_headings", &global_bin_headings, "-", "KLD sampling: bins over the heading circle", Between(1, 256));
  a->Visit("global_resample_ess_fraction", &global_resample_ess_fraction, "-", "resample the search when ESS < this * N",
           Range{0.0, 1.0, true, false});
  a->Visit("global_jitter_m", &global_jitter_m, "m", "position jitter of a resampled copy while searching", NonNegative());
  a->Visit("global_jitter_rad", &global_jitter_rad, "rad", "heading jitter of a resampled copy while searching", NonNegative());
  a->Visit("global_chamfer_sigma_m", &global_chamfer_sigma_m, "m", "sigma_c of the search's window likelihood", Positive());
  a->Visit("global_ok_mode_weight", &global_ok_mode_weight, "-", "the search decides when one mode holds this weight", Fraction());
  a->Visit("off_map_enter_m", &off_map_enter_m, "m",
           "off the map when the best particle's tail is farther than this from the roads (0 = off)", NonNegative());
  a->Visit("off_map_tail_m", &off_map_tail_m, "m", "recent trajectory tested for off-map / back on the map", Positive());
  a->Visit("off_map_return_m", &off_map_return_m, "m", "a particle's tail fits a road within this", Positive());
  a->Visit("off_map_return_fraction", &off_map_return_fraction, "-", "back on the map when this share of particles fit",
           Fraction());
  a->Visit("off_map_rejoin_window_m", &off_map_rejoin_window_m, "m", "window kept when the road is back", Positive());
  a->Visit("off_map_noise_factor", &off_map_noise_factor, "-", "diffusion multiplier while off the map", NonNegative());
  a->Visit("off_road_place_updates", &off_road_place_updates, "-",
           "off the road or the map, a confident place match weighs and resamples the cloud");
  a->Visit("fit_lost_cost_m", &fit_lost_cost_m, "m", "road fit lost: the best window's mean chamfer distance above this",
           Positive());
  a->Visit("fit_lost_travel_m", &fit_lost_travel_m, "m", "... over this much driving restarts the filter (0 = off)",
           NonNegative());
  a->Visit("fit_lost_quiet_m", &fit_lost_quiet_m, "m", "... only when no place match or fix was used for this long",
           NonNegative());
}

/// An extra measurement on the particles' current poses, evaluated by the owner of the filter on
/// every step whose input carries it (paper B's landmark likelihood on paper A's particles,
/// modules/mcl/pathmap/pathmap_window_filter.hpp). The filter keeps the summed log-likelihood of
/// each particle as pending evidence: it multiplies the window likelihood of every measurement
/// update until a resample has drawn from it (the window likelihood replaces the weight at each
/// update; the pending evidence must not be lost with it, nor counted twice after a resample).
class ParticleLikelihood {
 public:
  virtual ~ParticleLikelihood() = default;
  /// Adds log p(z | x_i, y_i, heading_i) (up to a constant shared by all particles) to log_w[i]
  /// for the n particles (map frame [m, rad]); returns false when the input had nothing to
  /// weigh (log_w untouched). Never throws.
  virtual bool AddLogLikelihood(const FilterInput& in, const float* x, const float* y, const float* heading,
                                size_t n, double* log_w) = 0;
};

class RoadMcl : public LocalizationFilter {
 public:
  /// Throws maploc::Error when params are invalid or the field is empty.
  RoadMcl(const RoadMclParams& params, const RoadField& field);

  std::string Name() const override { return "road"; }
  FilterOutput Update(const FilterInput& input) override;
  void Reset() override;
  void GetParticles(size_t max_count, std::vector<ParticlePose>* out) const override;
  /// Sets (nullptr: clears) the extra per-step measurement; not owned, must outlive the filter.
  void SetParticleLikelihood(ParticleLikelihood* term) { term_ = term; }

  // ---- pieces, public for tests and benchmarks ----
  /// PR-aided initialisation (paper A §2.2) around a map position; returns false when no road
  /// cell lies within 3 sigma of it (sigma_m <= 0: init_sigma_m).
  bool InitFromPlace(double x_m, double y_m, double heading_rad, bool heading_known,
                     double scale_prior, double sigma_m = 0.0);
  /// Initialisation around a known pose: particles drawn from its Gaussian, on the road or not
  /// (a vehicle drives in a lane, metres off the OSM centre-line). False for a non-finite pose
  /// or one outside the map.
  bool InitFromPose(const PosePrior& pose, double scale_prior);
  /// Exhaustive baseline: every road cell at exhaustive_spacing_m x exhaustive_headings.
  /// Returns the number of hypotheses.
  size_t InitExhaustive(double scale_prior);
  /// Sets the particles directly (tests): poses, scales, uniform weights.
  void SetParticles(const std::vector<ParticlePose>& particles);
  /// Replaces the trajectory window by points given in the current body frame [VO units].
  void SetWindow(const std::vector<Eigen::Vector2f>& q_body);
  /// Truncated chamfer cost of every particle against the current window [m] (SoA loop).
  void ComputeChamferCosts(std::vector<float>* costs) const;
  /// One measurement update: costs -> weights -> maybe resample. Returns true if resampled.
  bool MeasurementUpdate();
  /// Off the road or the map: one confident place match weighs the cloud, which is resampled
  /// (off_road_place_updates). Returns true if it did.
  bool OffRoadPlaceUpdate(const PlaceMatch& place);
  const std::vector<float>& weights() const { return w_; }
  /// Points of the matched window (K of the chamfer cost), the vehicle's own included.
  size_t window_points() const { return window_.qx().size(); }
  /// Travel the window's points span [m].
  double window_m() const { return window_.window_m(); }
  size_t size() const { return x_.size(); }
  double scale_mean() const { return scale_mean_; }
  double scale_std() const { return scale_std_; }
  double ugd_a() const { return ugd_a_; }
  double ugd_b() const { return ugd_b_; }
  FilterState state() const { return state_; }
  /// Off the map by the filter's own test (off_map_enter_m), not by a place label.
  bool off_map() const { return off_map_; }
  int64_t off_map_entries() const { return off_map_entries_; }
  int64_t window_restarts() const { return window_restarts_; }  // window_restart_after_bridge_s
  int64_t fit_lost_restarts() const { return fit_lost_restarts_; }  // fit_lost_*
  const RoadMclParams& params() const { return params_; }
  /// Hypotheses of the map-wide search (0 when it is not running).
  size_t global_hypotheses() const { return global_.tx.size(); }

 private:
  // Pieces of Update: the input checks (bad input is counted and skipped, never thrown), the
  // initialisation while NOT_INITIALIZED, the state from the estimate, the mutual check.
  bool AcceptVo(const FilterInput& in);
  bool AcceptPlace(const FilterInput& in);
  bool TryInitialise(const FilterInput& in, bool place_ok, double scale_prior);
  bool InitFromFix(const PositionFix& fix, double scale_prior);
  void AddFixLikelihood(const PositionFix& fix);
  void CountFix(const PositionFix& fix);
  void ObserveRoad(const FilterInput& in, bool place_ok, FilterOutput* out);
  void UpdateState(const FilterOutput& out);
  void MutualCheck(const PlaceMatch& place, FilterOutput* out);
  void PredictParticles(double dx, double dy, double dheading, const Eigen::Matrix3d& cov,
                        double noise_factor);
  void ClearWindow();
  bool AddPlaceAnchor(double x_m, double y_m);  // whether the window kept it
  // skip_weighed: leaves out the anchors already weighed once and the long-lived ones (the main
  // cloud's score under place_evidence_once).
  void AddPlaceCosts(std::vector<double>* log_w, bool skip_weighed = false) const;
  // node_heading: finite = the copies take it (place_inject_node_heading), NaN = their source's.
  void InjectNearPlace(double x_m, double y_m, double node_heading);
  void MaybeInjectNearPlace(const PlaceMatch& place, const FilterOutput& out);
  void FillOutput(FilterOutput* out) const;
  // Off the map (road_mcl_offmap.cpp): whether this update opportunity is off the map (no
  // chamfer update), switching the mode in and out; the tail costs.
  bool OffMapCheck();
  bool PlaceLabelTrusted(const PlaceMatch& place) const;
  void ObservePlaceLabel(const PlaceMatch& place);
  void TailCosts();
  void LeaveOffMap();
  void ResampleCloud();  // low-variance resampling of the main cloud by w_, pending evidence cleared
  // exp(-e_along^2 / (2 sp^2) - e_cross^2 / (2 sc^2)) of particle i's current pose against a match
  // (place_sigma_m along the database node's heading, or the particle's when the match has none;
  // place_cross_sigma_m across).
  double PlaceGaussian(size_t i, const PlaceMatch& place) const;
  void EstimateScale();
  void RedrawScales();
  void ComputeEstimate(FilterOutput* out);
  double ScalePrior(const OdometryIncrement& vo) const;
  void InitScale(double prior);
  double SampleScale();
  // Place sampling shared by InitFromPlace and the hypotheses: the road cells within 3 sigma of
  // a place (place_cells_, place_cum_; false when none) and one pose drawn from them.
  bool CollectPlaceCells(double px, double py, double sigma);
  void DrawNearPlace(double place_heading, bool heading_known, float* x, float* y, float* h);
  // Place hypotheses (road_mcl_hypotheses.cpp).
  void StepHypotheses(const FilterInput& in, bool place_ok, bool initialised_now, FilterOutput* out);
  void ObservePlaceHypotheses(const PlaceMatch& place, const FilterOutput& est);
  void SpawnHypothesis(const PlaceMatch& place);
  void PredictHypotheses(double dx, double dy, double dheading, const Eigen::Matrix3d& cov, double noise_factor);
  void ScoreHypotheses();
  void SwitchToHypothesis(size_t k);
  void DropHypothesis(size_t k);
  void SwapHypothesisArrays();
  void ClearHypotheses();
  // Long-lived place anchors (road_mcl_anchors.cpp).
  void FarAnchorsConfigure();
  void FarAnchorsClear();
  void FarAnchorsAdd();
  void FarAnchorsRecordPath();
  void FarAnchorsRebuild();
  double FarAnchorsWindowStart() const;
  bool FarAnchorVariance(double beyond_m, double* var_par, double* var_perp) const;
  void AddFarAnchorCosts(std::vector<double>* log_w) const;
  void AddPlaceEvidenceOnce(const PlaceMatch& place, bool anchor_kept);
  double MainScoreWithAnchors();

  RoadMclParams params_;
  RoadField field_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> n01_{0.0, 1.0};
  std::uniform_real_distribution<double> u01_{0.0, 1.0};

  // Particles, structure of arrays (the chamfer loop is the hot path).
  std::vector<float> x_, y_, h_, s_, b_, w_;  // b_: heading-rate bias [rad/m]
  std::vector<float> costs_;
  std::vector<int> resample_idx_;
  std::vector<float> tmp_;
  std::vector<int> gather_idx_;
  std::vector<std::pair<int64_t, float>> bins_;

  TrajectoryWindow window_;  // the VO trajectory window and the place anchors
  // The window un-bent for kBiasBins values of beta over +-4 std (the chamfer loop reads the
  // bin of each particle's beta: the loop stays the rigid one; <= 0.2 m from the exact bend).
  static constexpr int kBiasBins = 33;
  mutable std::vector<float> qxb_, qyb_;
  std::vector<double> log_w_;
  ParticleLikelihood* term_ = nullptr;
  std::vector<double> pending_log_w_;  // term_'s evidence not yet drawn from by a resample
  int64_t term_steps_ = 0;             // steps on which term_ weighed the particles

  // ---- map-only global localisation (road_mcl_global.cpp) ----
  // The hypotheses while searching: T_map_odo (translation, heading and its cos / sin), weight.
  struct GlobalCloud {
    std::vector<float> tx, ty, th, c, s, w;
    std::vector<float> tmp;
    std::vector<double> log_w;
    std::vector<int> idx, pick;
    std::vector<float> ax, ay, cc, ss, costs, wx, wy;  // chamfer job scratch, subsampled window
    std::vector<float> px, py, pc, ps;                  // current vehicle poses (cos, sin of heading)
    std::vector<uint64_t> bin_of;                       // mode bin of each hypothesis
    // The distance map resampled at global_grid_m (the search's look-ups stay in cache).
    std::vector<float> grid;
    int grid_w = 0, grid_h = 0;
    double grid_x0 = 0, grid_y0 = 0, grid_res = 1;
    uint64_t rng = 0;                                   // splitmix64 state of the jitter
    std::vector<uint64_t> keys;                         // bin hash table (KLD and mode)
    std::vector<double> key_w;
    std::vector<uint32_t> key_stamp;
    uint32_t stamp = 0;
    int updates = 0;
    bool judge = false;     // measured, the judgement (estimate, decision, resample) is due
    bool no_roads = false;  // the map has no road cell to start from
  };
  /// While NOT_INITIALIZED and nothing else initialised: starts, updates and decides the search;
  /// false while it has not started (out untouched), else fills out.
  bool GlobalStep(const FilterInput& in, bool vo_ok, double scale_prior, FilterOutput* out);
  size_t GlobalStart();
  void GlobalMeasure();
  void GlobalResample();
  bool GlobalEstimate(FilterOutput* out);
  void GlobalHandOver(double scale_prior);
  void GlobalClear();
  void GlobalPoses();
  static TrajectoryWindowSettings GlobalWindowSettings(const RoadMclParams& p);
  size_t GlobalCountBins(const std::vector<int>& idx, size_t n);
  GlobalCloud global_;
  TrajectoryWindow global_window_;  // the search's window (global_window_length_m)

  FilterState state_ = FilterState::kNotInitialized;
  int64_t last_fix_utime_ = std::numeric_limits<int64_t>::min();  // the last fix counted in fix_used
  bool mono_ = false;
  bool on_road_ = true;
  double scale_mean_ = 1.0, scale_std_ = 0.0, ugd_a_ = 1.0, ugd_b_ = 1.0;
  int mutual_disagree_ = 0;
  double disagree_x_ = 0, disagree_y_ = 0, disagree_travel_m_ = 0;
  int reinit_count_ = 0;
  double ess_ = 0.0;
  FilterCounters counters_;
  FilterOutput last_;
  // Off the map (road_mcl_offmap.cpp).
  bool off_map_ = false;
  // A database entry: a match is the same evidence as an earlier one only at the same node and
  // the same position (a standing vehicle, a burst repeating one look-alike node).
  struct PlaceEntry {
    int32_t node = -1;
    double x = 0, y = 0;
    bool Is(const PlaceMatch& p) const { return p.node_id == node && p.x == x && p.y == y; }
    void Set(const PlaceMatch& p) { node = p.node_id; x = p.x; y = p.y; }
  };
  // ok_needs_second_place: whether a match corroborated the place initialisation, and that match.
  bool corroborated_ = true;
  PlaceEntry init_entry_;
  void AwaitSecondPlace(const PlaceMatch& place);
  void ObserveSecondPlace(const PlaceMatch& place, const FilterOutput& est);
  // window_restart_after_bridge_s.
  int64_t window_restarts_ = 0;
  double bridged_s_ = 0;  // consecutive bridged (STATUS_DEGRADED) motion so far [s]
  void RestartWindowAfterBridge(const OdometryIncrement& vo);
  // Road fit lost (fit_lost_*): the best cost of the last update, the travel at which the costs
  // began to exceed fit_lost_cost_m (NaN: the last one did not) and at which a place match or fix
  // was last used.
  double best_cost_m_ = std::numeric_limits<double>::quiet_NaN();
  double fit_bad_since_m_ = std::numeric_limits<double>::quiet_NaN();
  double evidence_travel_m_ = -std::numeric_limits<double>::infinity();
  int64_t fit_lost_restarts_ = 0;
  bool RoadFitLost();
  void NoteEvidence(const FilterInput& in, bool place_ok);  // a place match, fix or prior used
  void RestartIfRoadFitLost(FilterOutput* out);
  bool rejoining_ = false;  // left the off-map mode, the cloud has not converged (state OK) since
  int64_t off_map_entries_ = 0;
  std::vector<float> tail_cost_;  // per particle [m]

  std::vector<Eigen::Vector2d> place_cells_;  // CollectPlaceCells
  std::vector<double> place_cum_;
  // Place hypotheses: hypothesis k owns particles [k M, (k + 1) M) of the h*_ arrays (M =
  // hypothesis_particles), swapped into x_ ... b_ for the shared loops.
  struct Hypothesis {
    int origin_node = -1;        // database node of the match that started it
    int support = 0;             // later matches at other nodes that landed on it
    double start_travel_m = 0;   // window_.travel_m() at its start
    double lead_since_m = -1;    // travel when its lead over the main cloud began (-1: none)
    double score = 0;            // last window score minus the main cloud's [-]
    double mx = 0, my = 0;       // particle mean [m]
  };
  std::vector<Hypothesis> hyps_;
  std::vector<float> hx_, hy_, hh_, hs_, hb_, hw_, hcosts_;
  std::vector<double> hlog_w_;
  std::vector<int> hidx_;
  double main_window_score_ = 0;  // log-mean-exp of the main cloud's window likelihood
  int switch_to_ = -1;            // the hypothesis ScoreHypotheses chose (-1: none)
  // Long-lived place anchors: every anchor the window took (oldest first; the ones still in the
  // window are scored by it), the coarse VO path back to the oldest, and per scored anchor its
  // body-frame position, bend and 1 / (2 s_m^2).
  struct FarAnchors {
    std::vector<TrajectoryWindow::PlaceAnchor> ring;
    struct PathPoint { double x, y, travel_m; };
    std::vector<PathPoint> path;  // oldest first [VO units, m]
    double since_path_m = 0;
    // Variances along the chord (stereo, mono) and across it per table step beyond the window [m^2].
    std::vector<double> var_stereo, var_mono, var_perp;
    double table_step_m = 5.0;
    std::vector<float> qx, qy, jx, jy, ux, uy, inv_par, inv_perp, mx, my;
    size_t scored = 0;
    int64_t forgotten = 0;
  };
  FarAnchors far_;
  std::vector<double> score_log_w_;  // MainScoreWithAnchors scratch
  PlaceEntry last_evidence_;  // the last match weighed once
};

}  // namespace maploc::mcl

namespace maploc {
namespace map { class Map; }
namespace mcl {
/// A RoadField view of a compiled map's distance map (the map must outlive the view).
RoadField FieldFromMap(const map::Map& m);
/// The shared map of a context, or a fresh Map::Compile of ctx.osm_path.
std::shared_ptr<const map::Map> MapFromContext(const FilterContext& ctx);
}  // namespace mcl
}  // namespace maploc
