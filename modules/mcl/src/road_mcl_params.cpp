// RoadMclParams: the checks Serialize cannot express (conditions between fields) and the presets.
#include <string>
#include <vector>

#include "maploc/mcl/road_mcl.hpp"

namespace maploc::mcl {

bool RoadMclParams::Validate(std::string* error) const {
  std::string e = params::Check(*this);
  if (e.empty() && !(ugd_high > ugd_low))
    e = "ugd_high: value " + std::to_string(ugd_high) + ", expected > ugd_low (" + std::to_string(ugd_low) + ")";
  if (e.empty() && global_min_particles > global_max_particles)
    e = "global_min_particles: value " + std::to_string(global_min_particles) + ", expected <= global_max_particles (" +
        std::to_string(global_max_particles) + ")";
  if (e.empty() && global_init && !(global_start_m <= global_window_length_m))
    e = "global_start_m: value " + std::to_string(global_start_m) + ", expected <= global_window_length_m (" +
        std::to_string(global_window_length_m) + ": the search starts on a window that long)";
  if (e.empty()) return true;
  if (error) *error = e;
  return false;
}

std::vector<params::Preset<RoadMclParams>> RoadMclParams::Presets() {
  return {
      {"paper_a",
       "paper A's filter (Yang et al.): place anchors (and with them the place evidence and the off-road place updates), "
       "heading-rate bias, place injection, the off-map test and place "
       "hypotheses off (the mutual check re-initialises)",
       [](RoadMclParams* p) {
         p->place_sigma_m = 0.0;
         p->heading_bias_std_rad_per_m = 0.0;
         p->place_inject_fraction = 0.0;
         p->off_map_enter_m = 0.0;
         p->hypothesis_particles = 0;
       }},
  };
}

}  // namespace maploc::mcl
