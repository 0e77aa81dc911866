#include "maploc/runtime/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "maploc/common/time.hpp"

namespace maploc::runtime {

ProgressBar::ProgressBar(std::string label, int64_t total, bool enabled)
    : label_(std::move(label)), total_(total), active_(enabled && total > 0 && isatty(STDERR_FILENO) != 0),
      start_ns_(SteadyNowNs()) {}

ProgressBar::~ProgressBar() { Finish(); }

void ProgressBar::Update(int64_t done) {
  if (!active_) return;
  const int64_t now = SteadyNowNs();
  if (now - last_draw_ns_ < 100000000 && done < total_) return;
  last_draw_ns_ = now;
  const double frac = std::clamp(static_cast<double>(done) / static_cast<double>(total_), 0.0, 1.0);
  const double elapsed_s = (now - start_ns_) * 1e-9;
  const double eta_s = frac > 1e-6 ? elapsed_s * (1.0 - frac) / frac : 0.0;
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(frac * kWidth);
  char bar[kWidth + 1];
  for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
  bar[kWidth] = 0;
  std::fprintf(stderr, "\r%s [%s] %5.1f%%  elapsed %.0fs  ETA %.0fs ", label_.c_str(), bar, frac * 100.0, elapsed_s,
               eta_s);
  std::fflush(stderr);
}

void ProgressBar::Finish() {
  if (!active_) return;
  Update(total_);
  std::fprintf(stderr, "\n");
  active_ = false;
}

}  // namespace maploc::runtime
