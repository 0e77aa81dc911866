#pragma once
// `maploc bench graph-online` (bench_online.cpp).
#include <string>

namespace maploc::graph {

struct OnlineBenchArgs {
  std::string data_dir;           // layout of ../shared/data
  std::string seq = "00";
  std::string odometry;           // KITTI-format VO trajectory of the same drive; empty: error model
  int max_frames = 0;             // 0: all
  double rate_hz = 2.0;           // optimisation rate [Hz]
  double budget_ms = 60.0;        // solver budget per step [ms]
  int window = 400;               // keyframes kept free
  double mcl_sigma_m = 1.5;       // simulated filter error std per axis [m]
  double mcl_sigma_deg = 2.0;     // ... heading [deg]
  double mcl_tau_s = 5.0;         // its correlation time [s]
  double landmark_spacing_m = 25; // one landmark per this much road [m]
  double landmark_range_m = 25;   // observation range [m]
  unsigned seed = 1;
};

int RunBenchGraphOnline(const OnlineBenchArgs& args);

}  // namespace maploc::graph
