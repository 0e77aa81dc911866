// Name -> field table of RoadMclParams for FilterContext::params overrides (strict: an unknown
// key is an error naming the closest valid key).
#include <algorithm>
#include <functional>
#include <map>
#include <string>

#include "maploc/common/error.hpp"
#include "maploc/common/strings.hpp"
#include "maploc/mcl/road_mcl.hpp"

namespace maploc::mcl {
namespace {


double ParseDouble(const std::string& key, const std::string& v) {
  double d = 0.0;
  if (!ParseWholeDouble(v, &d)) throw Error("mcl parameter '" + key + "': expected a number, got '" + v + "'");
  return d;
}

}  // namespace

namespace {
using OverrideTable = std::map<std::string, std::function<void(const std::string&, const std::string&)>>;

OverrideTable MakeTable(RoadMclParams* p) {
  OverrideTable table;
  auto dbl = [&](const char* name, double* f) {
    table[name] = [f](const std::string& k, const std::string& v) { *f = ParseDouble(k, v); };
  };
  auto integer = [&](const char* name, int* f) {
    table[name] = [f](const std::string& k, const std::string& v) {
      const double d = ParseDouble(k, v);
      if (d != static_cast<int>(d)) throw Error("mcl parameter '" + k + "': expected an integer, got '" + v + "'");
      *f = static_cast<int>(d);
    };
  };
  integer("num_particles", &p->num_particles);
  table["scale_model"] = [p](const std::string& k, const std::string& v) {
    if (v == "ggd") p->scale_model = ScaleModel::kGgd;
    else if (v == "ugd") p->scale_model = ScaleModel::kUgd;
    else throw Error("mcl parameter '" + k + "': expected ggd or ugd, got '" + v + "'");
  };
  dbl("window_length_m", &p->window_length_m);
  dbl("window_spacing_m", &p->window_spacing_m);
  integer("max_window_points", &p->max_window_points);
  dbl("update_spacing_m", &p->update_spacing_m);
  dbl("min_window_m", &p->min_window_m);
  dbl("chamfer_tau_m", &p->chamfer_tau_m);
  dbl("chamfer_sigma_m", &p->chamfer_sigma_m);
  dbl("lane_offset_m", &p->lane_offset_m);
  dbl("resample_ess_fraction", &p->resample_ess_fraction);
  dbl("trans_noise_frac", &p->trans_noise_frac);
  dbl("lateral_noise_m_per_sqrt_m", &p->lateral_noise_m_per_sqrt_m);
  dbl("heading_noise_rad_per_sqrt_m", &p->heading_noise_rad_per_sqrt_m);
  dbl("log_scale_noise_per_sqrt_m", &p->log_scale_noise_per_sqrt_m);
  dbl("stereo_log_scale_noise_per_sqrt_m", &p->stereo_log_scale_noise_per_sqrt_m);
  dbl("off_road_noise_factor", &p->off_road_noise_factor);
  dbl("stereo_scale_std", &p->stereo_scale_std);
  dbl("mono_scale_prior", &p->mono_scale_prior);
  dbl("mono_scale_prior_rel_std", &p->mono_scale_prior_rel_std);
  dbl("ugd_low", &p->ugd_low);
  dbl("ugd_high", &p->ugd_high);
  dbl("scale_redraw_fraction", &p->scale_redraw_fraction);
  dbl("min_scale_rel_std", &p->min_scale_rel_std);
  dbl("init_sigma_m", &p->init_sigma_m);
  dbl("init_heading_sigma_rad", &p->init_heading_sigma_rad);
  dbl("min_place_probability", &p->min_place_probability);
  table["exhaustive_init"] = [p](const std::string&, const std::string& v) {
    p->exhaustive_init = (v == "1" || v == "true");
  };
  dbl("exhaustive_spacing_m", &p->exhaustive_spacing_m);
  integer("exhaustive_headings", &p->exhaustive_headings);
  dbl("mode_bin_m", &p->mode_bin_m);
  dbl("mode_radius_m", &p->mode_radius_m);
  dbl("ok_mode_weight", &p->ok_mode_weight);
  dbl("ok_mode_std_m", &p->ok_mode_std_m);
  dbl("mutual_check_eps_m", &p->mutual_check_eps_m);
  integer("mutual_check_count", &p->mutual_check_count);
  dbl("mutual_check_consistency_m", &p->mutual_check_consistency_m);
  dbl("max_vo_step_m", &p->max_vo_step_m);
  dbl("heading_bias_std_rad_per_m", &p->heading_bias_std_rad_per_m);
  dbl("heading_bias_corr_m", &p->heading_bias_corr_m);
  table["seed"] = [p](const std::string& k, const std::string& v) {
    const double d = ParseDouble(k, v);
    if (d < 0 || d != static_cast<double>(static_cast<uint64_t>(d))) throw Error("mcl parameter '" + k + "': expected a non-negative integer, got '" + v + "'");
    p->seed = static_cast<uint64_t>(d);
  };
  dbl("place_sigma_m", &p->place_sigma_m);
  dbl("place_outlier_floor", &p->place_outlier_floor);
  integer("max_place_anchors", &p->max_place_anchors);
  dbl("place_anchor_spacing_m", &p->place_anchor_spacing_m);
  dbl("place_inject_fraction", &p->place_inject_fraction);
  dbl("place_inject_sigma_m", &p->place_inject_sigma_m);
  dbl("place_inject_min_m", &p->place_inject_min_m);
  return table;
}
}  // namespace

std::vector<std::string> RoadMclParamNames() {
  RoadMclParams p;
  std::vector<std::string> names;
  for (const auto& t : MakeTable(&p)) names.push_back(t.first);
  return names;
}

void ApplyOverrides(const std::map<std::string, std::string>& overrides, RoadMclParams* p) {
  const OverrideTable table = MakeTable(p);
  for (const auto& kv : overrides) {
    auto it = table.find(kv.first);
    if (it == table.end()) {
      std::vector<std::string> names;
      for (const auto& t : table) names.push_back(t.first);
      const std::string best = ClosestName(kv.first, names);
      throw Error("unknown mcl parameter '" + kv.first + "' (closest valid name: '" + best + "')");
    }
    it->second(kv.first, kv.second);
  }
  std::string err;
  if (!p->Validate(&err)) throw Error("mcl parameters: " + err);
}

}  // namespace maploc::mcl
