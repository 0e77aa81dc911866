#pragma once
// Graph file formats (the only place the graph library touches files):
//  - g2o 2-D: VERTEX_SE2 id x y th | VERTEX_XY id x y |
//    EDGE_SE2 i j dx dy dth I11 I12 I13 I22 I23 I33 | EDGE_SE2_XY i j x y I11 I12 I22 |
//    EDGE_PRIOR_SE2 i x y th I11 I12 I13 I22 I23 I33 | EDGE_PRIOR_XY i x y I11 I12 I22 |
//    FIX id... (information = upper triangle, row-major). Also the older TORO tags
//    VERTEX2 / EDGE2 (EDGE2 information order: I11 I12 I22 I33 I13 I23).
//  - Victoria Park text (GTSAM examples/Data/victoria_park.txt):
//    ODOMETRY i j dx dy dth C11 C12 C13 C22 C23 C33 | LANDMARK i j x y C11 C12 C22,
//    the trailing numbers being COVARIANCES; no initial values (chained odometry, landmarks
//    at their first sighting), landmark ids live in their own namespace.
// Errors throw maploc::Error naming file, line number, tag and what was expected.
#include <istream>
#include <string>

#include "maploc/graph/graph.hpp"

namespace maploc::graph {

struct G2oReadOptions {
  bool skip_unknown_tags = false;  // otherwise an unknown tag is an error
};

/// Reads a g2o file; `name` is used in error messages.
Graph ReadG2o(const std::string& path, const G2oReadOptions& options = {});
Graph ParseG2o(std::istream& in, const std::string& name, const G2oReadOptions& options = {});

/// Writes VERTEX_*, EDGE_* and FIX lines (17 significant digits) that ReadG2o reads back.
void WriteG2o(const Graph& graph, const std::string& path);
void WriteG2o(const Graph& graph, std::ostream& out);

/// Victoria Park landmark variables get ids kVictoriaLandmarkIdOffset + landmark id.
constexpr int64_t kVictoriaLandmarkIdOffset = 1000000000;

Graph ReadVictoriaPark(const std::string& path);
Graph ParseVictoriaPark(std::istream& in, const std::string& name);

/// Picks the reader by content: a first tag ODOMETRY or LANDMARK means Victoria Park text.
Graph ReadGraphFile(const std::string& path);

}  // namespace maploc::graph
