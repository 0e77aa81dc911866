#pragma once
// `maploc graph-map`: the enriched map (feature CSV) from a recorded MAP_UPDATE stream.
#include <string>

#include "maploc/graph/enrich.hpp"

namespace maploc::graph {

struct GraphMapArgs {
  std::string log;                     // run log recorded by `maploc run --record`
  std::string out;                     // feature CSV to write
  std::string osm;                     // the map whose projection MAP_UPDATE is in
  std::string features;                // the features the graph was given (merged), optional
  std::string compare;                 // a reference feature CSV to score the result against, optional
  std::string channel = "MAP_UPDATE";
  std::string note;                    // extra comment line
  EnrichParams enrich;
};

/// Reads every MAP_UPDATE of the log (the newest estimate per track wins, across graph
/// restarts), writes the enriched map, prints a table and a last line RESULT {json}. Throws
/// maploc::Error naming the file on a missing log or map.
int RunGraphMap(const GraphMapArgs& a);

}  // namespace maploc::graph
