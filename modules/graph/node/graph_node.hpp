#pragma once
// The graph node adapter (graph_node.cpp), registered as module type "graph".
#include <string>
#include <vector>

#include "maploc/graph/builder.hpp"
#include "maploc/graph/enrich.hpp"
#include "maploc/map/map.hpp"

namespace maploc::graph {

/// The `graph` section of a config: the node's own settings, and the builder (with its solver)
/// as the nested section `builder: {..., solver: {...}}`.
struct GraphNodeParams {
  double optimize_hz = 2.0;        // optimisation rate (DESIGN: 1-2 Hz) [Hz]
  double min_mode_weight = 0.5;    // POSE_MCL is a prior only when this unimodal [-]
  std::string vo_channel = "VO_DELTA";
  std::string mcl_channel = "POSE_MCL";
  std::string tracks_channel = "LANDMARK_TRACKS";
  std::string pose_channel = "POSE_SMOOTHED";
  std::string map_update_channel = "MAP_UPDATE";
  std::string features_csv;        // map features (ReadFeatureCsv / LoadFeatures); empty: none
  std::string osm;                 // the map whose projection a map-module feature CSV needs
  bool features_cov_known = true;  // map-module features: surveyed (matched landmarks are fixed)
  map::MapParams map;              // how that OSM extract is compiled (its projection)
  std::string map_out;             // the enriched map written here at Finish (empty: none)
  std::string map_out_note;        // an extra comment line of map_out (e.g. where the drive came from)
  EnrichParams enrich;             // what map_out keeps
  BuilderParams builder;

  template <typename A>
  void Serialize(A* a) {
    a->Visit("optimize_hz", &optimize_hz, "Hz", "optimisation rate", params::Range{0.0, 10.0, true, false});
    a->Visit("min_mode_weight", &min_mode_weight, "-", "POSE_MCL is a prior only when its mode weight is this high",
             params::Fraction());
    a->Visit("vo_channel", &vo_channel, "-", "VO_DELTA input");
    a->Visit("mcl_channel", &mcl_channel, "-", "POSE_MCL input");
    a->Visit("tracks_channel", &tracks_channel, "-", "LANDMARK_TRACKS input");
    a->Visit("pose_channel", &pose_channel, "-", "POSE_SMOOTHED output");
    a->Visit("map_update_channel", &map_update_channel, "-", "MAP_UPDATE output");
    a->Visit("features_csv", &features_csv, "-", "map features the landmarks are matched to (empty: none)");
    a->Visit("osm", &osm, "-", "OSM extract whose projection a map-module feature CSV needs");
    a->Visit("features_cov_known", &features_cov_known, "-",
             "map-module features are surveyed: matched landmarks become fixed nodes");
    a->VisitStruct("map", &map, "how the osm extract is compiled (the projection of its features)");
    a->Visit("map_out", &map_out, "-",
             "feature CSV written at the end: features_csv enriched with this drive's landmarks (empty: none)");
    a->Visit("map_out_note", &map_out_note, "-", "an extra comment line of map_out");
    a->VisitStruct("enrich", &enrich, "which landmarks map_out keeps, and their covariance floor");
    a->VisitStruct("builder", &builder, "graph construction and solver (GraphBuilder)");
  }
};

/// Registers the "graph" module type with the runtime.
void RegisterGraphNode();

/// Map features from a CSV file: id,x,y,cov_xx,cov_xy,cov_yy,cov_known (map frame, m, m^2;
/// cov_known 1 = surveyed: a landmark matched to it becomes a fixed node). Lines starting with
/// '#' or "id" are skipped. Throws maploc::Error naming file and line.
std::vector<MapFeature> ReadFeatureCsv(const std::string& path);

/// The node's `features_csv`: the format above when the header starts with "id,x,y,", else the
/// map module's feature CSV (map::ReadFeatureCsv: id,kind,lat_deg,lon_deg|x_m,y_m[,sxx_m2,..]),
/// projected with the map compiled from osm_path with map_params (the node's `map:` section,
/// which must match the mcl node's for the same projection; osm_path is then required). cov_known applies to the map-module format. Throws
/// maploc::Error naming the file.
std::vector<MapFeature> LoadFeatures(const std::string& path, const std::string& osm_path, bool cov_known,
                                     const map::MapParams& map_params = map::MapParams());

}  // namespace maploc::graph
