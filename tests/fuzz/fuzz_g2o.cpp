// The g2o reader (modules/graph): text through ParseG2o either becomes a graph or is refused with
// maploc::Error whose message is printable (bytes of the file are quoted escaped). A graph that
// reads is written with WriteG2o and read back to the same variables and edges.
#include <cstdint>
#include <sstream>
#include <string>

#include "fuzz_util.hpp"
#include "maploc/common/error.hpp"
#include "maploc/graph/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  maploc::graph::G2oReadOptions options;
  options.skip_unknown_tags = (data[0] & 1) != 0;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data) + 1, size - 1));
  maploc::graph::Graph graph;
  try {
    graph = maploc::graph::ParseG2o(in, "fuzz.g2o", options);
  } catch (const maploc::Error& e) {
    maploc::fuzz::CheckPrintable(e.what());
    return 0;
  }
  std::stringstream out;
  maploc::graph::WriteG2o(graph, out);
  maploc::graph::Graph again;
  try {
    again = maploc::graph::ParseG2o(out, "written.g2o");
  } catch (const maploc::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    maploc::fuzz::Check(false, "a graph that was read writes a file that reads back");
  }
  maploc::fuzz::Check(again.variables().size() == graph.variables().size() && again.edges().size() == graph.edges().size() &&
                          again.num_poses() == graph.num_poses(),
                      "the written graph has the same variables and edges");
  return 0;
}
