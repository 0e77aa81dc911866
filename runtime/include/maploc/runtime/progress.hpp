#pragma once
// A one-line progress bar with ETA for offline work, drawn on stderr only when it is a terminal
// (so logs and CI output stay clean). Redraws at most 10 times a second.
#include <cstdint>
#include <string>

namespace maploc::runtime {

class ProgressBar {
 public:
  /// `total` units of work (bytes, events, frames); `label` is printed before the bar.
  ProgressBar(std::string label, int64_t total, bool enabled = true);
  ~ProgressBar();
  void Update(int64_t done);
  void Finish();
  bool active() const { return active_; }

 private:
  std::string label_;
  int64_t total_;
  bool active_;
  int64_t start_ns_;
  int64_t last_draw_ns_ = 0;
};

}  // namespace maploc::runtime
