#include "maploc/graph/perturb.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include "maploc/common/error.hpp"

namespace maploc::graph {
namespace {

/// Standard normal draws from a 64-bit Mersenne Twister (its sequence is fixed by the C++
/// standard; std::normal_distribution's is not).
class Normal {
 public:
  explicit Normal(uint64_t seed) : rng_(seed) {}
  double Draw() {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    // u1 in (0, 1]: log(u1) finite.
    const double u1 = (static_cast<double>(rng_() >> 11) + 1.0) * 0x1.0p-53;
    const double u2 = static_cast<double>(rng_() >> 11) * 0x1.0p-53;
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * M_PI * u2);
    have_spare_ = true;
    return r * std::cos(2.0 * M_PI * u2);
  }

 private:
  std::mt19937_64 rng_;
  double spare_ = 0.0;
  bool have_spare_ = false;
};

uint64_t PairKey(int a, int b) {
  return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b);
}

}  // namespace

PerturbStats PerturbOdometryChain(Graph& graph, double heading_sigma_rad, uint64_t seed) {
  if (!std::isfinite(heading_sigma_rad) || heading_sigma_rad < 0.0) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "heading sigma %g rad: expected a finite value >= 0", heading_sigma_rad);
    throw Error(buf);
  }
  const std::vector<Variable>& vars = graph.variables();
  std::vector<int> poses;
  for (int v = 0; v < static_cast<int>(vars.size()); ++v) {
    if (vars[v].type == VariableType::kPose) poses.push_back(v);
  }
  if (poses.size() < 2) {
    throw Error("perturbing the odometry chain needs at least 2 poses, the graph has " + std::to_string(poses.size()));
  }
  std::sort(poses.begin(), poses.end(), [&](int a, int b) { return vars[a].id < vars[b].id; });
  // The first odometry edge per ordered variable pair (from, to).
  std::unordered_map<uint64_t, int> edge_of_pair;
  const std::vector<Edge>& edges = graph.edges();
  for (int k = 0; k < static_cast<int>(edges.size()); ++k) {
    if (edges[k].type == EdgeType::kOdometry) edge_of_pair.emplace(PairKey(edges[k].var0, edges[k].var1), k);
  }
  const std::vector<Variable> original = vars;
  std::vector<Variable>& mv = graph.mutable_variables();
  Normal normal(seed);
  PerturbStats stats;
  for (size_t i = 1; i < poses.size(); ++i) {
    const int a = poses[i - 1], b = poses[i];
    if (mv[b].fixed) {
      ++stats.kept_steps;
      continue;
    }
    SE2 T_a_b = Between(original[a].pose(), original[b].pose());
    bool chain = false;
    if (auto it = edge_of_pair.find(PairKey(a, b)); it != edge_of_pair.end()) {
      T_a_b = SE2::FromVector(edges[it->second].measurement);
      chain = true;
    } else if (auto jt = edge_of_pair.find(PairKey(b, a)); jt != edge_of_pair.end()) {
      T_a_b = SE2::FromVector(edges[jt->second].measurement).Inverse();
      chain = true;
    }
    if (chain) {
      // Drawn for every chain step, also at sigma 0, so a seed's noise sequence does not depend on the level.
      T_a_b = SE2(T_a_b.x, T_a_b.y, T_a_b.theta + heading_sigma_rad * normal.Draw());
      ++stats.chain_steps;
    } else {
      ++stats.kept_steps;
    }
    mv[b].value = (mv[a].pose() * T_a_b).vector();
  }
  return stats;
}

}  // namespace maploc::graph
