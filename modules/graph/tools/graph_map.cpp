// `maploc graph-map --log RUN.lcm --osm OSM --out MAP.csv [--features GIVEN.csv]`: the map a
// drive leaves behind, from its recorded MAP_UPDATE messages (the same merge as the graph
// node's map_out key, see node/map_out.hpp). --compare REF.csv scores the saved features
// against a reference map (nearest reference feature within 5 m).
#include "graph_map.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include <Eigen/LU>
#include <fmt/format.h>

#include "map_out.hpp"
#include "maploc/common/build_paths.hpp"
#include "maploc/common/data_dir.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/map/features.hpp"
#include "maploc/map_update_t.hpp"
#include "maploc/runtime/log_dispatch.hpp"
#include "graph_node.hpp"

namespace maploc::graph {
namespace {

struct Score {
  int n = 0, unmatched = 0;
  double mean_m = NAN, median_m = NAN, nees = NAN;  // nees: mean r^T (C + C_ref)^-1 r (2 if consistent)
};

Score CompareToReference(const std::vector<MapFeature>& saved, const std::vector<FeatureSource>& source,
                         const std::vector<MapFeature>& ref) {
  Score s;
  const FeatureIndex index(ref);
  std::vector<double> d;
  double nees = 0;
  for (size_t i = 0; i < saved.size(); ++i) {
    if (source[i] == FeatureSource::kMap) continue;
    const auto near = index.WithinRadius(saved[i].p_map, 5.0);
    if (near.empty()) {
      ++s.unmatched;
      continue;
    }
    const MapFeature& r = ref[near.front().index];
    const Eigen::Vector2d e = saved[i].p_map - r.p_map;
    d.push_back(e.norm());
    nees += e.dot((saved[i].cov_m2 + r.cov_m2).inverse() * e);
  }
  s.n = static_cast<int>(d.size());
  if (d.empty()) return s;
  std::sort(d.begin(), d.end());
  double sum = 0;
  for (double x : d) sum += x;
  s.mean_m = sum / d.size();
  s.median_m = d[d.size() / 2];
  s.nees = nees / d.size();
  return s;
}

}  // namespace

int RunGraphMap(const GraphMapArgs& a) {
  if (!std::filesystem::exists(a.log)) throw Error(a.log + ": run log not found");
  if (a.osm.empty()) throw Error("graph-map: --osm is required (the map frame of MAP_UPDATE)");
  const map::MapParams mp;
  const std::vector<MapFeature> given =
      a.features.empty() ? std::vector<MapFeature>() : LoadFeatures(a.features, a.osm, false, mp);
  LandmarkAccumulator kept;
  size_t messages = 0;
  std::vector<LandmarkEstimate> lms;
  runtime::LogDispatch log;
  log.On<map_update_t>(a.channel, [&](const map_update_t& m) {
    ++messages;
    lms.clear();
    for (int i = 0; i < m.num; ++i) {
      LandmarkEstimate l;
      l.track_id = m.track_id[i];
      l.feature_id = m.feature_id[i];
      l.p_map = Eigen::Vector2d(m.x[i], m.y[i]);
      l.cov << m.cov[i][0], m.cov[i][1], m.cov[i][1], m.cov[i][2];
      l.class_id = m.class_id[i];
      lms.push_back(l);
    }
    kept.Update(lms);
  });
  const runtime::LogDispatchStats read = log.Run(a.log);
  if (!read.clean()) std::fprintf(stderr, "warning: %s\n", read.Summary().c_str());
  if (messages == 0) throw Error(a.log + ": no " + a.channel + " messages (was the graph module running?)");
  const map::Projection projection = ProjectionOfOsm(a.osm, mp);
  const EnrichSummary s =
      WriteEnrichedMap(a.out, given, a.features, kept.Landmarks(), a.enrich, projection, a.note);
  fmt::print("{} {} messages, {} landmarks -> {}\n", a.channel, messages, kept.size(), a.out);
  fmt::print("  given {:4d}   matched (updated) {:4d}   new {:4d}   not saved: wide {} duplicate {} invalid {}\n",
             s.given, s.matched, s.added, s.dropped_wide, s.dropped_duplicate, s.dropped_invalid);
  JsonObject j;
  j.Add("log", a.log);
  j.Add("out", a.out);
  j.Add("given", s.given);
  j.Add("matched", s.matched);
  j.Add("added", s.added);
  j.Add("dropped_wide", s.dropped_wide);
  j.Add("dropped_duplicate", s.dropped_duplicate);
  if (!a.compare.empty()) {
    // Read back what was written: the score is the file's, at its printed precision.
    const std::vector<MapFeature> saved = map::ReadFeatureCsv(a.out, projection, 1.0);
    std::vector<FeatureSource> source;
    for (const EnrichedFeature& e : EnrichMap(given, kept.Landmarks(), a.enrich)) source.push_back(e.source);
    const Score sc = CompareToReference(saved, source, LoadFeatures(a.compare, a.osm, false, mp));
    fmt::print("  against {}: {} saved landmarks within 5 m of a reference feature ({} not), error mean {:.3f} m, "
               "median {:.3f} m, NEES {:.2f} (2 if the covariances fit)\n",
               a.compare, sc.n, sc.unmatched, sc.mean_m, sc.median_m, sc.nees);
    j.Add("compare", a.compare);
    j.Add("compared", sc.n);
    j.Add("compare_far", sc.unmatched);
    j.Add("map_error_mean_m", sc.mean_m);
    j.Add("map_error_median_m", sc.median_m);
    j.Add("map_nees", sc.nees);
  }
  fmt::print("RESULT {}\n", j.Str());
  return 0;
}

}  // namespace maploc::graph
