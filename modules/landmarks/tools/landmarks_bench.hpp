#pragma once
// `maploc bench landmarks` (see landmarks_bench.cpp).
#include <cstdint>

namespace maploc::landmarks {

struct BenchOptions {
  int scans = 2000;                // scans per repeat [-]
  int repeats = 5;                 // repeats (medians over them) [-]
  double landmarks_in_view = 50;   // mean landmarks inside the view [-]
  double detections = 30;          // mean detections per scan (landmarks + clutter) [-]
  double clutter = 5;              // mean clutter detections per scan [-]
  uint32_t seed = 1;
  int pin_cpu = -1;                // pin the process to this CPU (-1: no pinning)
};

/// Prints the table and the RESULT line; returns the exit code.
int RunLandmarksBench(const BenchOptions& opt);

}  // namespace maploc::landmarks
