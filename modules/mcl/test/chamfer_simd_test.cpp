// The SIMD chamfer kernels (AVX2, AVX-512) against the scalar loop and against hand-computed
// costs. The SIMD kernels compute each particle's terms with the scalar loop's float operations
// and sum them in its order (one particle per lane), so their costs must equal the scalar ones
// bit for bit: there is no tolerance to derive. Kernels this CPU cannot run fall back to the
// scalar loop (and then trivially match it); the scalar kernel can be forced on any machine.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "../src/chamfer_kernels.hpp"
#include "maploc/map/map.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;
using namespace maploc::mcl;

namespace {

constexpr ChamferKernel kSimdKernels[] = {ChamferKernel::kAvx2, ChamferKernel::kAvx512};

// Restores the automatic kernel choice when a test leaves (also on a failed REQUIRE).
struct KernelGuard {
  ~KernelGuard() { SetChamferKernel(ChamferKernel::kAuto); }
};

void RequireSameCosts(const std::vector<float>& ref, const std::vector<float>& got, ChamferKernel kernel) {
  REQUIRE(got.size() == ref.size());
  size_t bad = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    if (std::memcmp(&got[i], &ref[i], sizeof(float)) == 0) continue;
    if (bad++ < 5) UNSCOPED_INFO(ChamferKernelName(kernel) << " particle " << i << ": " << got[i] << " vs scalar " << ref[i]);
  }
  CHECK(bad == 0);
}

const map::Map& Kitti06Map() {
  static const map::Map m =
      map::Map::Compile(std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/kitti_06.osm", map::MapParams{});
  return m;
}

// An on-road cell near the grid centre (the distance map is 0 on the centre-lines).
Eigen::Vector2d RoadPointNearCentre(const RoadField& f) {
  double best = 1e18;
  Eigen::Vector2d p(0, 0);
  for (int iy = 0; iy < f.height; iy += 2)
    for (int ix = 0; ix < f.width; ix += 2) {
      if (f.Cell(ix, iy) > 0.5 * f.resolution_m) continue;
      const double d = std::hypot(ix - f.width / 2.0, iy - f.height / 2.0);
      if (d < best) { best = d; p = f.CellCentre(ix, iy); }
    }
  return p;
}

// Particles that stress the kernels: inside the map, straddling each grid edge (windows partly
// off the grid), wholly outside, and non-finite.
std::vector<ParticlePose> EdgeParticles(const RoadField& f, size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const double w = (f.width - 1) * f.resolution_m, h = (f.height - 1) * f.resolution_m;
  std::vector<ParticlePose> ps;
  for (size_t i = 0; i < n; ++i) {
    double x = f.x0_m + u(rng) * w, y = f.y0_m + u(rng) * h;
    switch (i % 8) {
      case 1: x = f.x0_m + (u(rng) - 0.5) * 40; break;      // west edge
      case 2: x = f.x0_m + w + (u(rng) - 0.5) * 40; break;  // east edge
      case 3: y = f.y0_m + (u(rng) - 0.5) * 40; break;      // south edge
      case 4: y = f.y0_m + h + (u(rng) - 0.5) * 40; break;  // north edge
      case 5: x = f.x0_m - 500 - 1000 * u(rng); break;      // off the grid
      default: break;
    }
    ParticlePose p{static_cast<float>(x), static_cast<float>(y), static_cast<float>((u(rng) - 0.5) * 2 * M_PI),
                   static_cast<float>(0.9 + 0.2 * u(rng)), 1.0f};
    if (i == 6) p.x = std::numeric_limits<float>::quiet_NaN();
    if (i == 14) p.heading_rad = std::numeric_limits<float>::infinity();
    ps.push_back(p);
  }
  return ps;
}

// Drives a filter over the KITTI 06 map on a winding VO path so that its window (and, with the
// bias model on, its 33 un-bent copies) is a real trajectory window of `steps` points.
RoadMcl DrivenFilter(const RoadField& field, double bias_std, int steps) {
  RoadMclParams p;
  p.num_particles = 2000;
  p.window_length_m = 1000;
  p.max_window_points = 200;
  p.heading_bias_std_rad_per_m = bias_std;
  p.fit_lost_travel_m = 0;  // the path ignores the roads: a lost road fit would restart the window
  RoadMcl mcl(p, field);
  const Eigen::Vector2d start = RoadPointNearCentre(field);
  REQUIRE(mcl.InitFromPlace(start.x(), start.y(), 0.0, false, 1.0));
  FilterInput in;
  in.has_vo = true;
  for (int i = 0; i < steps; ++i) {
    in.vo.dx = 1.5;  // > window_spacing_m / scale: one window point per step
    in.vo.dy = 0.0;
    in.vo.dheading = 0.03 * std::sin(i / 15.0);
    mcl.Update(in);
  }
  return mcl;
}

// A job over these arrays: a w x h grid, windows of k points (bins of k in qx, qy), one particle
// per element of ax, its bin in `bin` (empty: every particle reads bin 0).
ChamferJob Job(const std::vector<float>& grid, int w, int h, float tau, const std::vector<float>& qx,
               const std::vector<float>& qy, size_t k, const std::vector<float>& ax, const std::vector<float>& ay,
               const std::vector<float>& c, const std::vector<float>& s, const std::vector<int>& bin) {
  ChamferJob job;
  job.grid = grid.data();
  job.width = w;
  job.height = h;
  job.tau = tau;
  job.win_x = qx.data();
  job.win_y = qy.data();
  job.k = k;
  job.n = ax.size();
  job.ax = ax.data();
  job.ay = ay.data();
  job.c = c.data();
  job.s = s.data();
  job.bin = bin.empty() ? nullptr : bin.data();
  return job;
}

}  // namespace

TEST_CASE("SIMD chamfer kernels equal the scalar loop bit for bit on the KITTI 06 map", "[mcl][chamfer]") {
  KernelGuard guard;
  const RoadField field = FieldFromMap(Kitti06Map());
  for (double bias_std : {0.0, 3.0e-4}) {
    CAPTURE(bias_std);
    RoadMcl mcl = DrivenFilter(field, bias_std, 164);
    const size_t k = mcl.window_points();
    // The real filter's window of ~165 points; not a multiple of the lane counts (tails used).
    INFO("window points " << k);
    REQUIRE(k > 150);
    REQUIRE(k % 16 != 0);
    for (int set = 0; set < 2; ++set) {
      // Set 0: the filter's own particles (spread headings and biases: many bias bins, so lane
      // groups of one bin and mixed ones); set 1: 3001 edge, off-grid and non-finite particles
      // (not a multiple of the lane counts: a padded last group).
      if (set == 1) mcl.SetParticles(EdgeParticles(field, 3001, 7));
      SetChamferKernel(ChamferKernel::kScalar);
      REQUIRE(ActiveChamferKernel() == ChamferKernel::kScalar);
      std::vector<float> ref;
      mcl.ComputeChamferCosts(&ref);
      // The scalar costs are means of terms in [0, tau]; off-grid particles cost tau exactly.
      const float tau = static_cast<float>(mcl.params().chamfer_tau_m);
      size_t off_grid = 0;
      for (size_t i = 0; i < ref.size(); ++i) {
        REQUIRE(ref[i] >= 0.0f);
        REQUIRE(ref[i] <= tau * (1 + 1e-6f));
        if (ref[i] == Approx(tau).epsilon(1e-6)) ++off_grid;
      }
      if (set == 1) REQUIRE(off_grid >= 3001 / 8);  // at least the off-grid eighth
      for (ChamferKernel kernel : kSimdKernels) {
        SetChamferKernel(kernel);
        std::vector<float> got;
        mcl.ComputeChamferCosts(&got);
        RequireSameCosts(ref, got, kernel);
      }
    }
  }
}

TEST_CASE("chamfer kernels give hand-computed costs for every tail length", "[mcl][chamfer]") {
  // A plane d(ix, iy) = 0.5 ix + 0.25 iy [m] on a 9 x 7 grid: bilinear interpolation is exact,
  // so a point at grid coordinates (gx, gy) costs min(0.5 gx + 0.25 gy, tau) inside
  // [0, 8) x [0, 6) and tau elsewhere (the last row and column are excluded by the cell test;
  // tau = 4.5 lies inside the plane's range, so both the truncation and a wrongly included
  // edge cell change the cost).
  const int w = 9, h = 7;
  std::vector<float> grid(static_cast<size_t>(w) * h);
  for (int iy = 0; iy < h; ++iy)
    for (int ix = 0; ix < w; ++ix) grid[static_cast<size_t>(iy) * w + ix] = 0.5f * ix + 0.25f * iy;
  const float tau = 4.5f;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(-2.0f, 10.0f);
  for (size_t k = 1; k <= 40; ++k) {
    CAPTURE(k);
    // Identity particles (ax = ay = 0, c = 1, s = 0) read the window as grid coordinates; a
    // second particle shifts and rotates it by 90 deg: g = (1 - qy, 2 + qx).
    std::vector<float> qx(k), qy(k);
    for (size_t j = 0; j < k; ++j) {
      qx[j] = u(rng);
      qy[j] = u(rng);
      if (j % 5 == 0) qx[j] = static_cast<float>(w - 1);                          // on the excluded column
      if (j % 7 == 0) qy[j] = 0.0f;                                               // on the first row
      if (j % 6 == 1) qy[j] = static_cast<float>(h - 1);                          // on the excluded row
      if (j % 6 == 1 && j % 5 != 0) qx[j] = 0.5f * static_cast<float>(j % 4);
      if (j % 11 == 3) qx[j] = std::nextafter(static_cast<float>(w - 1), 0.0f);  // just inside
    }
    const std::vector<float> ax = {0.0f, 1.0f}, ay = {0.0f, 2.0f}, c = {1.0f, 0.0f}, s = {0.0f, 1.0f};
    const ChamferJob job = Job(grid, w, h, tau, qx, qy, k, ax, ay, c, s, {});
    auto expected = [&](int i) {
      double sum = 0;
      for (size_t j = 0; j < k; ++j) {
        const double gx = i == 0 ? qx[j] : 1.0 - qy[j], gy = i == 0 ? qy[j] : 2.0 + qx[j];
        const bool in = gx >= 0 && gy >= 0 && gx < w - 1 && gy < h - 1;
        sum += in ? std::min(0.5 * gx + 0.25 * gy, static_cast<double>(tau)) : tau;
      }
      return sum / k;
    };
    for (ChamferKernel kernel : {ChamferKernel::kScalar, ChamferKernel::kAvx2, ChamferKernel::kAvx512}) {
      CAPTURE(ChamferKernelName(kernel));
      std::vector<float> costs(2, -1.0f);
      RunChamferKernel(job, costs.data(), kernel);
      // Float terms of a double formula: each term within a few float ulps of 10 (grid values
      // and coordinates below 10), the sum within K ulps of tau.
      for (int i = 0; i < 2; ++i) REQUIRE(costs[i] == Approx(expected(i)).margin(1e-5));
    }
  }
}

TEST_CASE("the scalar chamfer kernel can be forced and unsupported kernels fall back", "[mcl][chamfer]") {
  KernelGuard guard;
  SetChamferKernel(ChamferKernel::kScalar);
  REQUIRE(ActiveChamferKernel() == ChamferKernel::kScalar);
  SetChamferKernel(ChamferKernel::kAuto);
  const ChamferKernel automatic = ActiveChamferKernel();
  REQUIRE(automatic != ChamferKernel::kAuto);
  REQUIRE(ChamferKernelSupported(automatic));
  REQUIRE(ChamferKernelSupported(ChamferKernel::kScalar));
  REQUIRE(std::string(ChamferKernelName(ChamferKernel::kAvx2)) == "avx2");
  // An empty window costs 0 on every path.
  const float cells[4] = {1.0f, 1.0f, 1.0f, 1.0f};
  const float one = 1.0f, zero = 0.0f;
  ChamferJob job;
  job.grid = cells;
  job.width = job.height = 2;
  job.n = 1;
  job.k = 0;
  job.ax = job.ay = job.s = &zero;
  job.c = &one;
  for (ChamferKernel kernel : {ChamferKernel::kScalar, ChamferKernel::kAvx2, ChamferKernel::kAvx512}) {
    float cost = -1.0f;
    RunChamferKernel(job, &cost, kernel);
    REQUIRE(cost == 0.0f);
  }
}

TEST_CASE("chamfer kernels equal the scalar loop with a bin per particle and padded groups", "[mcl][chamfer]") {
  // A random grid, three windows (bins) of 23 points and 37 particles whose bins change from
  // particle to particle, so every SIMD lane group mixes windows and the last one is padded.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const int w = 40, h = 30;
  std::vector<float> grid(static_cast<size_t>(w) * h);
  for (float& v : grid) v = 20.0f * u(rng);
  const size_t k = 23, n = 37;
  std::vector<float> qx(3 * k), qy(3 * k);
  for (size_t j = 0; j < 3 * k; ++j) {
    qx[j] = 30.0f * u(rng) - 15.0f;
    qy[j] = 30.0f * u(rng) - 15.0f;
  }
  std::vector<float> ax(n), ay(n), c(n), s(n);
  std::vector<int> bin(n);
  for (size_t i = 0; i < n; ++i) {
    ax[i] = 50.0f * u(rng) - 5.0f;  // some windows leave the grid
    ay[i] = 40.0f * u(rng) - 5.0f;
    const float a = 6.2832f * u(rng), sc = 0.5f + u(rng);
    c[i] = sc * std::cos(a);
    s[i] = sc * std::sin(a);
    bin[i] = static_cast<int>((i * 7 + i / 3) % 3);
  }
  ChamferJob job = Job(grid, w, h, 15.0f, qx, qy, k, ax, ay, c, s, bin);
  std::vector<float> ref(n);
  RunChamferKernel(job, ref.data(), ChamferKernel::kScalar);
  // The scalar costs are means of terms in [0, tau] and not all alike.
  REQUIRE(*std::min_element(ref.begin(), ref.end()) >= 0.0f);
  REQUIRE(*std::max_element(ref.begin(), ref.end()) <= 15.0f);
  REQUIRE(*std::max_element(ref.begin(), ref.end()) > *std::min_element(ref.begin(), ref.end()) + 1.0f);
  for (ChamferKernel kernel : kSimdKernels) {
    std::vector<float> got(n, -1.0f);
    RunChamferKernel(job, got.data(), kernel);
    RequireSameCosts(ref, got, kernel);
  }
}

TEST_CASE("chamfer kernels equal the scalar loop when the padded last group mixes windows", "[mcl][chamfer]") {
  // Sorted by bin, 21 particles fill the last lane group of both kernels (16..23 of 8 lanes,
  // 16..31 of 16) with two bin-0 particles and three of bin 1 before the padding: a mixed group
  // that must read each lane's own window. (The filter meets it with its 200-particle place
  // hypotheses and 16 lanes.) The two windows differ, so a lane scored on the wrong one shows.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const int w = 60, h = 50;
  std::vector<float> grid(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) grid[static_cast<size_t>(y) * w + x] = 0.3f * static_cast<float>(x) + 2.0f * u(rng);
  const size_t k = 19, n = 21;
  std::vector<float> qx(2 * k), qy(2 * k);
  for (size_t j = 0; j < k; ++j) {
    qx[j] = -10.0f + static_cast<float>(j);  // bin 0: along x
    qy[j] = 0.0f;
    qx[k + j] = 0.0f;  // bin 1: along y
    qy[k + j] = -10.0f + static_cast<float>(j);
  }
  std::vector<float> ax(n), ay(n), c(n), s(n);
  std::vector<int> bin(n);
  for (size_t i = 0; i < n; ++i) {
    ax[i] = 20.0f + 20.0f * u(rng);
    ay[i] = 15.0f + 20.0f * u(rng);
    c[i] = 1.0f;
    s[i] = 0.0f;
    bin[i] = i < 18 ? 0 : 1;
  }
  ChamferJob job = Job(grid, w, h, 30.0f, qx, qy, k, ax, ay, c, s, bin);
  std::vector<float> ref(n);
  RunChamferKernel(job, ref.data(), ChamferKernel::kScalar);
  // Scored on bin 0's window instead, a bin-1 particle's cost would change: the windows differ.
  std::vector<int> all0(n, 0);
  job.bin = all0.data();
  std::vector<float> as0(n);
  RunChamferKernel(job, as0.data(), ChamferKernel::kScalar);
  for (size_t i = 18; i < n; ++i) REQUIRE(std::abs(as0[i] - ref[i]) > 0.1f);
  job.bin = bin.data();
  for (ChamferKernel kernel : kSimdKernels) {
    std::vector<float> got(n, -1.0f);
    RunChamferKernel(job, got.data(), kernel);
    RequireSameCosts(ref, got, kernel);
  }
}
