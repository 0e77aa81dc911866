// Map-only global localisation of RoadMcl (road_mcl.hpp, the global_* parameters): the search
// over the whole map that starts when no place match, pose prior or fix has initialised the
// filter.
//
// Why not the exhaustive baseline (exhaustive_init): it starts on an empty window and the first
// resample shrinks every hypothesis of the map to num_particles, while a 10 m window cannot tell
// the roads apart; the truth is gone after the first update, and the mode rule (0.6 of the weight)
// then reports OK on whichever road won the draw. Here:
//  - the search starts on a window of global_start_m, the hypotheses sit on the road cells with
//    the road's two directions (the vehicle drives along the road), and each is a rigid
//    transform T_map_odo of the odometry frame: it needs no prediction per step, only its
//    chamfer cost at an update (a subsampled window: K = global_window_points);
//  - resampling (ESS) sizes the cloud by KLD sampling over (x, y, heading) bins, so the cloud
//    stays large while the road shape is still ambiguous and shrinks as modes die;
//  - the copies of a resampled hypothesis are jittered about their current pose (position and
//    heading), which refines the grid of the initial hypotheses and follows the VO drift;
//  - the state is INITIALIZING until one mode holds global_ok_mode_weight of the weight.
#include <algorithm>
#include <cmath>

#include "maploc/common/se2.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/mcl/sampling.hpp"

#include "chamfer_kernels.hpp"

namespace maploc::mcl {
namespace {

// KLD sampling (Fox 2003, algorithms.md §7): particles needed so that the K-L divergence between
// the sample-based and the true posterior over k occupied bins stays below epsilon with
// probability 1 - delta (z its upper quantile): the Wilson-Hilferty chi-square approximation.
double KldParticles(size_t k, double epsilon, double z) {
  if (k < 2) return 1.0;
  const double km1 = static_cast<double>(k - 1);
  const double a = 2.0 / (9.0 * km1);
  const double t = 1.0 - a + std::sqrt(a) * z;
  return km1 / (2.0 * epsilon) * t * t * t;
}

// Bin key of (x, y, heading bin).
uint64_t BinKey(float x, float y, uint64_t bh, float inv_bin) {
  const int64_t bx = static_cast<int64_t>(std::floor(x * inv_bin)) + (1 << 23);
  const int64_t by = static_cast<int64_t>(std::floor(y * inv_bin)) + (1 << 23);
  return (static_cast<uint64_t>(bx & 0xFFFFFF) << 32) | (static_cast<uint64_t>(by & 0xFFFFFF) << 8) | bh;
}

// Heading quadrant of (cos, sin) as floor((h + pi) / (pi / 2)) (ComputeEstimate's), without trig.
uint64_t Quadrant(float c, float s) {
  if (s < 0.0f) return c < 0.0f ? 0 : 1;
  return c > 0.0f ? 2 : 3;
}

// One of nb heading bins of (cos, sin) through the pseudo-angle (monotonic in the angle, no trig).
uint64_t HeadingBin(float c, float s, int nb) {
  const float d = std::abs(c) + std::abs(s);
  const float r = d > 0.0f ? c / d : 1.0f;  // 1 .. -1 over [0, pi]
  const float a = s >= 0.0f ? 1.0f - r : 3.0f + r;  // [0, 4)
  return static_cast<uint64_t>(std::clamp(static_cast<int>(a * 0.25f * nb), 0, nb - 1));
}

// splitmix64 (Steele et al. 2014): the search's jitter draws ~10^5 numbers per resample; an
// approximately normal draw is the Irwin-Hall sum of four 16-bit uniforms, scaled to unit std.
uint64_t SplitMix(uint64_t* x) {
  uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
float FastNormal(uint64_t* x) {
  const uint64_t r = SplitMix(x);
  const float u = static_cast<float>((r & 0xFFFF) + ((r >> 16) & 0xFFFF) + ((r >> 32) & 0xFFFF) + (r >> 48));
  // Sum of four U(0, 65535): mean 2 * 65535, variance 4 * 65536^2 / 12.
  return (u - 131070.0f) * (1.7320508f / 65536.0f);
}

}  // namespace

TrajectoryWindowSettings RoadMcl::GlobalWindowSettings(const RoadMclParams& p) {
  TrajectoryWindowSettings w;
  w.length_m = p.global_window_length_m;
  w.spacing_m = std::max(p.window_spacing_m, p.global_window_length_m / std::max(p.global_window_points, 2));
  w.max_points = static_cast<size_t>(std::max(p.global_window_points, 2)) + 2;
  w.lane_offset_m = p.lane_offset_m;
  w.max_anchors = 0;
  return w;
}

void RoadMcl::GlobalClear() {
  // The search ends (hand-over or another initialisation): its buffers are released and its
  // window starts again from the current pose.
  global_ = GlobalCloud{};
  global_window_.Clear();
}

// Open-addressing table of bin keys (stamped, so clearing is O(1)): returns the slot of `key`,
// inserting it with weight 0. The table holds at least twice as many slots as particles.
namespace {
size_t Slot(std::vector<uint64_t>& keys, std::vector<uint32_t>& stamps, std::vector<double>& w, uint32_t stamp,
            uint64_t key, bool* inserted) {
  const size_t mask = keys.size() - 1;
  size_t i = static_cast<size_t>((key * 0x9E3779B97F4A7C15ull) >> 20) & mask;
  while (stamps[i] == stamp && keys[i] != key) i = (i + 1) & mask;
  *inserted = stamps[i] != stamp;
  if (*inserted) {
    stamps[i] = stamp;
    keys[i] = key;
    w[i] = 0.0;
  }
  return i;
}

void PrepareTable(size_t n, std::vector<uint64_t>* keys, std::vector<uint32_t>* stamps, std::vector<double>* w,
                  uint32_t* stamp) {
  size_t cap = 1024;
  while (cap < 2 * n) cap *= 2;
  if (keys->size() < cap) {
    keys->assign(cap, 0);
    stamps->assign(cap, 0);
    w->assign(cap, 0.0);
    *stamp = 0;
  }
  if (++*stamp == 0) {
    std::fill(stamps->begin(), stamps->end(), 0u);
    *stamp = 1;
  }
}
}  // namespace

size_t RoadMcl::GlobalStart() {
  GlobalCloud& g = global_;
  const double res = field_.resolution_m;
  const int step = std::max(1, static_cast<int>(std::lround(params_.global_spacing_m / res)));
  const float on_road = static_cast<float>(params_.init_on_road_cell_factor * res * step);
  const double ox = global_window_.odo_x(), oy = global_window_.odo_y(), oh = global_window_.odo_h();
  const int nh = params_.global_headings;
  // Without a tangent look-up (analytic test fields): headings evenly over the circle.
  const bool tangent = static_cast<bool>(field_.tangent_heading_rad);
  const int ndir = tangent ? 2 : params_.global_bin_headings;
  g.tx.clear(); g.ty.clear(); g.th.clear(); g.c.clear(); g.s.clear();
  for (int iy = 0; iy < field_.height; iy += step)
    for (int ix = 0; ix < field_.width; ix += step) {
      if (field_.Cell(ix, iy) > on_road) continue;
      const Eigen::Vector2d p = field_.CellCentre(ix, iy);
      const double t0 = tangent ? field_.tangent_heading_rad(p.x(), p.y()) : 0.0;
      for (int d = 0; d < ndir; ++d)
        for (int j = 0; j < nh; ++j) {
          const double heading = t0 + 2.0 * M_PI * d / ndir + (j - 0.5 * (nh - 1)) * params_.global_heading_step_rad;
          // The vehicle at p with this heading: T_map_odo = pose * T_odo_body^-1.
          const double th = WrapAngle(heading - oh);
          const double c = std::cos(th), s = std::sin(th);
          g.tx.push_back(static_cast<float>(p.x() - (c * ox - s * oy)));
          g.ty.push_back(static_cast<float>(p.y() - (s * ox + c * oy)));
          g.th.push_back(static_cast<float>(th));
          g.c.push_back(static_cast<float>(c));
          g.s.push_back(static_cast<float>(s));
        }
    }
  const size_t n = g.tx.size();
  if (n == 0) return 0;
  g.w.assign(n, 1.0f / static_cast<float>(n));
  g.updates = 0;
  // The search draws from its own generator: the filter's stays untouched until the hand-over, so
  // a place match, prior or fix that ends the search initialises exactly as without it.
  g.rng = params_.seed ^ 0x5DEECE66Dull;
  // The distance map at global_grid_m, sampled from the fine one (bilinear): a 0.5 m map of a
  // city extract is hundreds of MB, and 10^5 hypotheses x K look-ups would miss the cache on
  // nearly every one. Not finer than the map itself.
  const int f = std::max(1, static_cast<int>(std::lround(params_.global_grid_m / res)));
  g.grid_res = res * f;
  g.grid_w = (field_.width - 1) / f + 1;
  g.grid_h = (field_.height - 1) / f + 1;
  g.grid_x0 = field_.x0_m;
  g.grid_y0 = field_.y0_m;
  g.grid.resize(static_cast<size_t>(g.grid_w) * g.grid_h);
  for (int iy = 0; iy < g.grid_h; ++iy)
    for (int ix = 0; ix < g.grid_w; ++ix)
      g.grid[static_cast<size_t>(iy) * g.grid_w + ix] = field_.Cell(std::min(ix * f, field_.width - 1),
                                                                   std::min(iy * f, field_.height - 1));
  // Scratch for the largest cloud the search can hold (no allocation while it runs).
  const size_t cap = std::max(n, static_cast<size_t>(params_.global_max_particles));
  for (auto* v : {&g.tx, &g.ty, &g.th, &g.c, &g.s, &g.w, &g.tmp, &g.ax, &g.ay, &g.cc, &g.ss, &g.costs, &g.px, &g.py,
                  &g.pc, &g.ps})
    v->reserve(cap);
  g.log_w.reserve(cap);
  g.idx.reserve(cap);
  g.pick.reserve(cap);
  g.bin_of.reserve(cap);
  PrepareTable(cap, &g.keys, &g.key_stamp, &g.key_w, &g.stamp);
  return n;
}

void RoadMcl::GlobalMeasure() {
  GlobalCloud& g = global_;
  const double scale = mono_ ? scale_mean_ : 1.0;
  if (global_window_.dirty()) global_window_.Rebuild(scale);
  const std::vector<float>& qx = global_window_.qx();
  const std::vector<float>& qy = global_window_.qy();
  const size_t k = qx.size();
  const size_t kg = std::min(k, static_cast<size_t>(params_.global_window_points));
  // Evenly over the window, the vehicle's own point (the last) included.
  g.wx.resize(kg);
  g.wy.resize(kg);
  for (size_t j = 0; j < kg; ++j) {
    const size_t src = kg > 1 ? (k - 1) - (j * (k - 1)) / (kg - 1) : k - 1;
    g.wx[j] = qx[src];
    g.wy[j] = qy[src];
  }
  const size_t n = g.tx.size();
  const float ox = static_cast<float>(global_window_.odo_x()), oy = static_cast<float>(global_window_.odo_y());
  const double oh = global_window_.odo_h();
  const float co = static_cast<float>(std::cos(oh)), so = static_cast<float>(std::sin(oh));
  const float inv_res = static_cast<float>(1.0 / g.grid_res);
  const float sc = static_cast<float>(scale) * inv_res;
  const float x0 = static_cast<float>(g.grid_x0), y0 = static_cast<float>(g.grid_y0);
  g.ax.resize(n); g.ay.resize(n); g.cc.resize(n); g.ss.resize(n); g.costs.resize(n);
  for (size_t i = 0; i < n; ++i) {
    // Current pose = T_map_odo * odometry pose; its heading th + oh by the angle sum.
    g.ax[i] = (g.tx[i] + g.c[i] * ox - g.s[i] * oy - x0) * inv_res;
    g.ay[i] = (g.ty[i] + g.s[i] * ox + g.c[i] * oy - y0) * inv_res;
    g.cc[i] = (g.c[i] * co - g.s[i] * so) * sc;
    g.ss[i] = (g.s[i] * co + g.c[i] * so) * sc;
  }
  ChamferJob job;
  job.grid = g.grid.data();
  job.width = g.grid_w;
  job.height = g.grid_h;
  job.tau = static_cast<float>(params_.chamfer_tau_m);
  job.win_x = g.wx.data();
  job.win_y = g.wy.data();
  job.k = kg;
  job.n = n;
  job.ax = g.ax.data();
  job.ay = g.ay.data();
  job.c = g.cc.data();
  job.s = g.ss.data();
  RunChamferKernel(job, g.costs.data());
  // The window likelihood of the tracking filter, replacing the previous weight.
  const double inv = 1.0 / (2.0 * params_.global_chamfer_sigma_m * params_.global_chamfer_sigma_m);
  g.log_w.resize(n);
  for (size_t i = 0; i < n; ++i) g.log_w[i] = -static_cast<double>(g.costs[i]) * g.costs[i] * inv;
  NormaliseLogWeights(g.log_w, &g.w);
  ++g.updates;
  ++counters_.measurement_updates;
}

void RoadMcl::GlobalPoses() {
  GlobalCloud& g = global_;
  const size_t n = g.tx.size();
  const float ox = static_cast<float>(global_window_.odo_x()), oy = static_cast<float>(global_window_.odo_y());
  const float co = static_cast<float>(std::cos(global_window_.odo_h())), so = static_cast<float>(std::sin(global_window_.odo_h()));
  g.px.resize(n); g.py.resize(n); g.pc.resize(n); g.ps.resize(n);
  for (size_t i = 0; i < n; ++i) {
    g.px[i] = g.tx[i] + g.c[i] * ox - g.s[i] * oy;
    g.py[i] = g.ty[i] + g.s[i] * ox + g.c[i] * oy;
    g.pc[i] = g.c[i] * co - g.s[i] * so;
    g.ps[i] = g.s[i] * co + g.c[i] * so;
  }
}

size_t RoadMcl::GlobalCountBins(const std::vector<int>& idx, size_t n) {
  GlobalCloud& g = global_;
  PrepareTable(n, &g.keys, &g.key_stamp, &g.key_w, &g.stamp);
  const float inv_bin = static_cast<float>(1.0 / params_.global_bin_m);
  const int nb = params_.global_bin_headings;
  size_t k = 0;
  for (size_t m = 0; m < n; ++m) {
    const int i = idx[m];
    if (m > 0 && idx[m - 1] == i) continue;
    bool inserted = false;
    Slot(g.keys, g.key_stamp, g.key_w, g.stamp, BinKey(g.px[i], g.py[i], HeadingBin(g.pc[i], g.ps[i], nb), inv_bin),
         &inserted);
    k += inserted;
  }
  return k;
}

void RoadMcl::GlobalResample() {
  GlobalCloud& g = global_;
  const size_t n_in = g.tx.size();
  LowVarianceResample(g.w, static_cast<double>(SplitMix(&g.rng) >> 11) * 0x1.0p-53, &g.idx);
  // KLD: the bins the resampled set occupies decide its size.
  const size_t k = GlobalCountBins(g.idx, n_in);
  const double want = KldParticles(k, params_.global_kld_epsilon, params_.global_kld_z);
  const size_t n = static_cast<size_t>(std::clamp(want, static_cast<double>(params_.global_min_particles),
                                                  static_cast<double>(params_.global_max_particles)));
  g.pick.resize(n);
  for (size_t m = 0; m < n; ++m) g.pick[m] = g.idx[(m * n_in) / n];
  auto gather = [&](std::vector<float>& v) {
    g.tmp.resize(n);
    for (size_t m = 0; m < n; ++m) g.tmp[m] = v[g.pick[m]];
    v.swap(g.tmp);
  };
  gather(g.tx); gather(g.ty); gather(g.th); gather(g.c); gather(g.s);
  gather(g.px); gather(g.py);
  // Jitter every copy but the first of its source about its current pose: the heading turns by
  // a small d (first order, renormalised), the translation keeps the current position + noise.
  const float ox = static_cast<float>(global_window_.odo_x()), oy = static_cast<float>(global_window_.odo_y());
  const float sj = static_cast<float>(params_.global_jitter_m), sh = static_cast<float>(params_.global_jitter_rad);
  for (size_t m = 1; m < n; ++m) {
    if (g.pick[m] != g.pick[m - 1]) continue;
    const float px = g.px[m] + sj * FastNormal(&g.rng), py = g.py[m] + sj * FastNormal(&g.rng);
    const float d = sh * FastNormal(&g.rng);
    float c = g.c[m] - g.s[m] * d, s = g.s[m] + g.c[m] * d;
    const float inv = 1.0f / std::sqrt(c * c + s * s);
    c *= inv; s *= inv;
    g.th[m] += d;
    g.c[m] = c; g.s[m] = s;
    g.tx[m] = px - (c * ox - s * oy);
    g.ty[m] = py - (s * ox + c * oy);
  }
  g.w.assign(n, 1.0f / static_cast<float>(n));
  ++counters_.resamples;
}

// The dominant mode as in ComputeEstimate (heaviest mode_bin_m x heading-quadrant bin, then the
// hypotheses within mode_radius_m and 45 deg of its centroid), in O(N) through the bin table.
// True when the mode decides the search. Needs GlobalPoses.
bool RoadMcl::GlobalEstimate(FilterOutput* out) {
  GlobalCloud& g = global_;
  const size_t n = g.tx.size();
  PrepareTable(n, &g.keys, &g.key_stamp, &g.key_w, &g.stamp);
  const float inv_bin = static_cast<float>(1.0 / params_.mode_bin_m);
  g.bin_of.resize(n);
  uint64_t best_key = 0;
  double best_w = -1.0;
  for (size_t i = 0; i < n; ++i) {
    bool inserted = false;
    const uint64_t key = BinKey(g.px[i], g.py[i], Quadrant(g.pc[i], g.ps[i]), inv_bin);
    g.bin_of[i] = key;
    const size_t slot = Slot(g.keys, g.key_stamp, g.key_w, g.stamp, key, &inserted);
    g.key_w[slot] += g.w[i];
    if (g.key_w[slot] > best_w) { best_w = g.key_w[slot]; best_key = key; }
  }
  double cx = 0, cy = 0, cs = 0, ccos = 0, cw = 0, total = 0;
  for (size_t i = 0; i < n; ++i) {
    total += g.w[i];
    if (g.bin_of[i] != best_key) continue;
    cx += g.w[i] * g.px[i]; cy += g.w[i] * g.py[i];
    cs += g.w[i] * g.ps[i]; ccos += g.w[i] * g.pc[i];
    cw += g.w[i];
  }
  if (!(cw > 0) || !(total > 0)) return false;
  cx /= cw; cy /= cw;
  const double cn = std::max(std::hypot(cs, ccos), 1e-12);
  const float cch = static_cast<float>(ccos / cn), sch = static_cast<float>(cs / cn);
  const double r2 = params_.mode_radius_m * params_.mode_radius_m;
  double mw = 0, mx = 0, my = 0, mxx = 0, myy = 0, mxy = 0, ms = 0, mc = 0;
  for (size_t i = 0; i < n; ++i) {
    const double ex = g.px[i] - cx, ey = g.py[i] - cy;
    if (ex * ex + ey * ey > r2) continue;
    if (g.pc[i] * cch + g.ps[i] * sch < static_cast<float>(M_SQRT1_2)) continue;  // cos(h - ch) < cos 45 deg
    const double w = g.w[i];
    mw += w; mx += w * ex; my += w * ey; mxx += w * ex * ex; myy += w * ey * ey; mxy += w * ex * ey;
    ms += w * g.ps[i]; mc += w * g.pc[i];
  }
  if (!(mw > 0)) return false;
  mx /= mw; my /= mw;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  cov(0, 0) = std::max(0.0, mxx / mw - mx * mx);
  cov(1, 1) = std::max(0.0, myy / mw - my * my);
  cov(0, 1) = cov(1, 0) = mxy / mw - mx * my;
  const double r = std::min(1.0, std::hypot(ms, mc) / mw);  // mean resultant length
  cov(2, 2) = -2.0 * std::log(std::max(r, 1e-12));          // circular variance of the heading
  out->x = cx + mx;
  out->y = cy + my;
  out->heading_rad = std::atan2(ms, mc);
  out->cov = cov;
  out->mode_weight = mw / total;
  const double pos_std = std::sqrt(cov(0, 0) + cov(1, 1));
  return out->mode_weight >= params_.global_ok_mode_weight && pos_std <= params_.ok_mode_std_m;
}

void RoadMcl::GlobalHandOver(double scale_prior) {
  GlobalCloud& g = global_;
  InitScale(scale_prior);
  LowVarianceResample(g.w, u01_(rng_), &g.idx);
  const size_t n_in = g.tx.size();
  const size_t n = static_cast<size_t>(params_.num_particles);
  x_.resize(n); y_.resize(n); h_.resize(n); s_.resize(n); b_.resize(n); w_.assign(n, 1.0f / n);
  for (size_t m = 0; m < n; ++m) {
    const int i = g.idx[(m * n_in) / n];
    x_[m] = g.px[i];
    y_[m] = g.py[i];
    h_[m] = std::atan2(g.ps[i], g.pc[i]);
    s_[m] = static_cast<float>(SampleScale());
    b_[m] = static_cast<float>(params_.heading_bias_std_rad_per_m * n01_(rng_));
  }
  pending_log_w_.clear();
  corroborated_ = true;  // the road's shape decided, not one match
  ++counters_.inits;
  GlobalClear();
}

// One step of the search. Its work is split over two steps so that no step holds both halves:
// a step measures (the chamfer cost of every hypothesis), the next one judges (estimate,
// decision, KLD resample); measurements wait for the judgement.
bool RoadMcl::GlobalStep(const FilterInput& in, bool vo_ok, double scale_prior, FilterOutput* out) {
  if (!params_.global_init) return false;
  GlobalCloud& g = global_;
  if (vo_ok) global_window_.Append(in.vo.dx, in.vo.dy, in.vo.dheading, mono_ ? scale_mean_ : 1.0);
  out->state = FilterState::kInitializing;
  if (g.tx.empty()) {
    if (g.no_roads || global_window_.window_m() < params_.global_start_m) return false;
    if (GlobalStart() == 0) {
      g.no_roads = true;  // a map without road cells: nothing to search (not retried every step)
      return false;
    }
  } else if (g.judge) {
    g.judge = false;
    GlobalPoses();
    const bool decided = GlobalEstimate(out);
    out->ess = EffectiveSampleSize(g.w);
    if (decided) {
      GlobalHandOver(scale_prior);
      state_ = FilterState::kOk;
      ComputeEstimate(out);
      out->state = FilterState::kOk;
      out->num_particles = static_cast<int32_t>(x_.size());
      ess_ = EffectiveSampleSize(w_);
      out->ess = ess_;
      return true;
    }
    if (out->ess < params_.global_resample_ess_fraction * static_cast<double>(g.tx.size())) GlobalResample();
    out->num_particles = static_cast<int32_t>(g.tx.size());
    return true;
  }
  if (g.updates == 0 || global_window_.since_update_m() >= params_.update_spacing_m) {
    global_window_.MarkUpdated();
    GlobalMeasure();
    g.judge = true;
    out->measurement_applied = true;
  }
  out->num_particles = static_cast<int32_t>(g.tx.size());
  return true;
}

}  // namespace maploc::mcl
