#include "maploc/map/edt.hpp"

#include <cmath>
#include <limits>

namespace maploc::map {

void SquaredEdt(const std::vector<uint8_t>& seeds, int w, int h, std::vector<float>* sq_dist,
                std::vector<int32_t>* nearest_seed) {
  const size_t n = static_cast<size_t>(w) * h;
  constexpr int32_t kNone = std::numeric_limits<int32_t>::min() / 4;  // "no seed" row, far away
  // Pass 1 (columns): nearest seed row per cell. For a binary image F-H's 1-D transform along a
  // column is just the distance to the nearest seed above or below, found with a downward sweep
  // (nearest above) and an upward sweep (nearest below), both walking memory contiguously.
  std::vector<int32_t> row(n);
  {
    std::vector<int32_t> last(w, kNone);
    for (int y = 0; y < h; ++y) {
      const uint8_t* s = seeds.data() + static_cast<size_t>(y) * w;
      int32_t* r = row.data() + static_cast<size_t>(y) * w;
      for (int x = 0; x < w; ++x) {
        if (s[x]) last[x] = y;
        r[x] = last[x];
      }
    }
    std::vector<int32_t> next(w, -kNone);
    for (int y = h - 1; y >= 0; --y) {
      const uint8_t* s = seeds.data() + static_cast<size_t>(y) * w;
      int32_t* r = row.data() + static_cast<size_t>(y) * w;
      for (int x = 0; x < w; ++x) {
        if (s[x]) next[x] = y;
        if (next[x] - y < y - r[x]) r[x] = next[x];
      }
    }
  }
  // Pass 2 (rows): lower envelope of the parabolas f(q) + (x - q)^2 (F-H Algorithm 1), where
  // f(q) = (y - row(q))^2; columns without any seed contribute no parabola.
  if (sq_dist) sq_dist->assign(n, std::numeric_limits<float>::infinity());
  if (nearest_seed) nearest_seed->assign(n, -1);
  std::vector<int> v(w);
  std::vector<double> z(w + 1);
  std::vector<int64_t> f(w);
  for (int y = 0; y < h; ++y) {
    const int32_t* r = row.data() + static_cast<size_t>(y) * w;
    int k = -1;
    for (int q = 0; q < w; ++q) {
      if (r[q] == kNone || r[q] == -kNone) continue;
      const int64_t dy = y - r[q];
      f[q] = dy * dy;
      if (k < 0) {
        k = 0;
        v[0] = q;
        z[0] = -std::numeric_limits<double>::infinity();
        z[1] = std::numeric_limits<double>::infinity();
        continue;
      }
      double s;
      for (;;) {
        const int p = v[k];
        // Intersection of the parabolas rooted at q and p (F-H eq. in §2.1).
        s = static_cast<double>((f[q] + int64_t(q) * q) - (f[p] + int64_t(p) * p)) / (2.0 * (q - p));
        if (s > z[k]) break;
        --k;  // z[0] = -inf guarantees k stays >= 0
      }
      ++k;
      v[k] = q;
      z[k] = s;
      z[k + 1] = std::numeric_limits<double>::infinity();
    }
    if (k < 0) continue;  // no seed anywhere in the image
    float* out_d = sq_dist ? sq_dist->data() + static_cast<size_t>(y) * w : nullptr;
    int32_t* out_i = nearest_seed ? nearest_seed->data() + static_cast<size_t>(y) * w : nullptr;
    int j = 0;
    for (int q = 0; q < w; ++q) {
      while (z[j + 1] < q) ++j;
      const int p = v[j];
      if (out_d) out_d[q] = static_cast<float>(int64_t(q - p) * (q - p) + f[p]);
      if (out_i) out_i[q] = r[p] * w + p;
    }
  }
}

}  // namespace maploc::map
