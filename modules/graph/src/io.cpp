#include "maploc/graph/io.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <unordered_map>
#include <vector>

#include <Eigen/LU>

#include "maploc/common/error.hpp"
#include "maploc/common/strings.hpp"

namespace maploc::graph {
namespace {

struct Line {
  std::string text;
  int number = 0;
  std::vector<std::string> tokens;
};

class LineError {
 public:
  LineError(const std::string& name, const Line& l) : name_(name), line_(l) {}
  [[noreturn]] void Fail(const std::string& what) const {
    throw Error(name_ + ":" + std::to_string(line_.number) + ": " +
                (line_.tokens.empty() ? std::string() : PrintableExcerpt(line_.tokens[0]) + ": ") + what);
  }

 private:
  const std::string& name_;
  const Line& line_;
};

double ParseDouble(const std::string& tok, const LineError& err, int field) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(tok.c_str(), &end);
  if (end == tok.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) {
    err.Fail("field " + std::to_string(field) + " '" + PrintableExcerpt(tok) + "' is not a finite number");
  }
  return v;
}

int64_t ParseId(const std::string& tok, const LineError& err, int field) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(tok.c_str(), &end, 10);
  if (end == tok.c_str() || *end != '\0' || errno == ERANGE || v < 0) {
    err.Fail("field " + std::to_string(field) + " '" + PrintableExcerpt(tok) + "' is not a non-negative integer id");
  }
  return v;
}

void ExpectCount(const Line& l, const LineError& err, size_t numbers, const char* layout) {
  if (l.tokens.size() != numbers + 1) {
    err.Fail("expected " + std::to_string(numbers) + " values (" + layout + "), got " +
             std::to_string(l.tokens.size() - 1));
  }
}

std::vector<double> Numbers(const Line& l, const LineError& err, size_t from) {
  std::vector<double> v;
  for (size_t i = from; i < l.tokens.size(); ++i) v.push_back(ParseDouble(l.tokens[i], err, static_cast<int>(i)));
  return v;
}

Eigen::Matrix3d Upper3(double a11, double a12, double a13, double a22, double a23, double a33) {
  Eigen::Matrix3d m;
  m << a11, a12, a13, a12, a22, a23, a13, a23, a33;
  return m;
}
Eigen::Matrix2d Upper2(double a11, double a12, double a22) {
  Eigen::Matrix2d m;
  m << a11, a12, a12, a22;
  return m;
}

void CheckInformation(const Eigen::Matrix3d& m, int n, const LineError& err, const char* what) {
  std::string why;
  if (!ValidateInformation(m, n, &why)) {
    // ValidateInformation speaks of information matrices; say covariance where that was given.
    if (std::string(what) == "covariance") {
      const auto p = why.find("information");
      if (p != std::string::npos) why.replace(p, 11, "covariance");
    }
    err.Fail(why);
  }
}

std::vector<Line> ReadLines(std::istream& in) {
  std::vector<Line> lines;
  std::string text;
  int number = 0;
  while (std::getline(in, text)) {
    ++number;
    Line l;
    l.number = number;
    std::istringstream ss(text);
    std::string tok;
    while (ss >> tok) {
      if (tok[0] == '#') break;
      l.tokens.push_back(tok);
    }
    if (!l.tokens.empty()) lines.push_back(std::move(l));
  }
  return lines;
}

std::ifstream Open(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Error(path + ": cannot open graph file");
  return f;
}

}  // namespace

namespace {

bool IsEdgeTag(const std::string& tag) {
  return tag == "EDGE_SE2" || tag == "EDGE2" || tag == "EDGE_SE2_XY" || tag == "EDGE_PRIOR_SE2" ||
         tag == "EDGE_PRIOR_XY";
}

/// First pass: a vertex line is added; edge and FIX lines are kept for the later passes.
void ReadVertexLine(const Line& l, const LineError& err, const G2oReadOptions& options, Graph* graph,
                    std::vector<const Line*>* edges, std::vector<const Line*>* fixes) {
  const std::string& tag = l.tokens[0];
  if (tag == "VERTEX_SE2" || tag == "VERTEX2") {
    ExpectCount(l, err, 4, "id x y theta");
    const int64_t id = ParseId(l.tokens[1], err, 1);
    const auto v = Numbers(l, err, 2);
    graph->AddPose(id, SE2(v[0], v[1], v[2]));
  } else if (tag == "VERTEX_XY") {
    ExpectCount(l, err, 3, "id x y");
    const int64_t id = ParseId(l.tokens[1], err, 1);
    const auto v = Numbers(l, err, 2);
    graph->AddPoint(id, Eigen::Vector2d(v[0], v[1]));
  } else if (IsEdgeTag(tag)) {
    edges->push_back(&l);
  } else if (tag == "FIX") {
    fixes->push_back(&l);
  } else if (!options.skip_unknown_tags) {
    err.Fail("unknown tag (expected VERTEX_SE2, VERTEX_XY, EDGE_SE2, EDGE_SE2_XY, EDGE_PRIOR_SE2, "
             "EDGE_PRIOR_XY, FIX, VERTEX2 or EDGE2)");
  }
}

void RequireVertex(const Graph& graph, const LineError& err, int64_t id, VariableType type) {
  const int i = graph.VariableIndex(id);
  if (i < 0) err.Fail("refers to undeclared vertex " + std::to_string(id));
  if (graph.variables()[i].type != type) {
    err.Fail("vertex " + std::to_string(id) + " must be a " + (type == VariableType::kPose ? "VERTEX_SE2" : "VERTEX_XY"));
  }
}

/// A 2x2 information matrix from its upper triangle, checked.
Eigen::Matrix2d CheckedInformation2(double i11, double i12, double i22, const LineError& err) {
  const Eigen::Matrix2d info = Upper2(i11, i12, i22);
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  m.topLeftCorner<2, 2>() = info;
  CheckInformation(m, 2, err, "information");
  return info;
}

/// Second pass: an edge line (all vertices are known by now).
void ReadEdgeLine(const Line& l, const LineError& err, Graph* graph) {
  const std::string& tag = l.tokens[0];
  if (tag == "EDGE_SE2" || tag == "EDGE2") {
    ExpectCount(l, err, 11, "i j dx dy dtheta and 6 information values");
    const int64_t i = ParseId(l.tokens[1], err, 1), j = ParseId(l.tokens[2], err, 2);
    const auto v = Numbers(l, err, 3);
    // TORO's EDGE2 orders the information as I11 I12 I22 I33 I13 I23.
    const Eigen::Matrix3d info = tag == "EDGE_SE2" ? Upper3(v[3], v[4], v[5], v[6], v[7], v[8])
                                                   : Upper3(v[3], v[4], v[7], v[5], v[8], v[6]);
    CheckInformation(info, 3, err, "information");
    RequireVertex(*graph, err, i, VariableType::kPose);
    RequireVertex(*graph, err, j, VariableType::kPose);
    if (i == j) err.Fail("edge connects vertex " + std::to_string(i) + " to itself");
    graph->AddOdometryEdge(i, j, SE2(v[0], v[1], v[2]), info);
  } else if (tag == "EDGE_SE2_XY") {
    ExpectCount(l, err, 7, "i j x y and 3 information values");
    const int64_t i = ParseId(l.tokens[1], err, 1), j = ParseId(l.tokens[2], err, 2);
    const auto v = Numbers(l, err, 3);
    const Eigen::Matrix2d info = CheckedInformation2(v[2], v[3], v[4], err);
    RequireVertex(*graph, err, i, VariableType::kPose);
    RequireVertex(*graph, err, j, VariableType::kPoint);
    graph->AddPoseLandmarkEdge(i, j, Eigen::Vector2d(v[0], v[1]), info);
  } else if (tag == "EDGE_PRIOR_SE2") {
    ExpectCount(l, err, 10, "i x y theta and 6 information values");
    const int64_t i = ParseId(l.tokens[1], err, 1);
    const auto v = Numbers(l, err, 2);
    const Eigen::Matrix3d info = Upper3(v[3], v[4], v[5], v[6], v[7], v[8]);
    CheckInformation(info, 3, err, "information");
    RequireVertex(*graph, err, i, VariableType::kPose);
    graph->AddPosePrior(i, SE2(v[0], v[1], v[2]), info);
  } else {  // EDGE_PRIOR_XY
    ExpectCount(l, err, 6, "i x y and 3 information values");
    const int64_t i = ParseId(l.tokens[1], err, 1);
    const auto v = Numbers(l, err, 2);
    const Eigen::Matrix2d info = CheckedInformation2(v[2], v[3], v[4], err);
    RequireVertex(*graph, err, i, VariableType::kPoint);
    graph->AddPointPrior(i, Eigen::Vector2d(v[0], v[1]), info);
  }
}

/// Third pass: FIX id [id ...].
void ReadFixLine(const Line& l, const LineError& err, Graph* graph) {
  if (l.tokens.size() < 2) err.Fail("expected at least one vertex id");
  for (size_t k = 1; k < l.tokens.size(); ++k) {
    const int64_t id = ParseId(l.tokens[k], err, static_cast<int>(k));
    if (graph->VariableIndex(id) < 0) err.Fail("fixes undeclared vertex " + std::to_string(id));
    graph->SetFixed(id, true);
  }
}

}  // namespace

Graph ParseG2o(std::istream& in, const std::string& name, const G2oReadOptions& options) {
  const std::vector<Line> lines = ReadLines(in);
  Graph graph;
  std::vector<const Line*> edges, fixes;
  // Vertices first (files need not declare them before use), then edges, then FIX.
  for (const Line& l : lines) {
    const LineError err(name, l);
    try {
      ReadVertexLine(l, err, options, &graph, &edges, &fixes);
    } catch (const Error& e) {
      const std::string what = e.what();
      if (what.rfind(name + ":", 0) == 0) throw;
      err.Fail(what.substr(what.find(": ") + 2));  // "graph: duplicate variable id 3" -> with the line
    }
  }
  for (const Line* lp : edges) ReadEdgeLine(*lp, LineError(name, *lp), &graph);
  for (const Line* lp : fixes) ReadFixLine(*lp, LineError(name, *lp), &graph);
  return graph;
}

Graph ReadG2o(const std::string& path, const G2oReadOptions& options) {
  std::ifstream f = Open(path);
  return ParseG2o(f, path, options);
}

void WriteG2o(const Graph& graph, std::ostream& out) {
  out << std::setprecision(17);
  const auto& vars = graph.variables();
  for (const Variable& v : vars) {
    if (v.type == VariableType::kPose) {
      out << "VERTEX_SE2 " << v.id << ' ' << v.value.x() << ' ' << v.value.y() << ' ' << v.value.z() << '\n';
    } else {
      out << "VERTEX_XY " << v.id << ' ' << v.value.x() << ' ' << v.value.y() << '\n';
    }
  }
  for (const Edge& e : graph.edges()) {
    const Eigen::Matrix3d& I = e.information;
    const Eigen::Vector3d& z = e.measurement;
    switch (e.type) {
      case EdgeType::kOdometry:
        out << "EDGE_SE2 " << vars[e.var0].id << ' ' << vars[e.var1].id << ' ' << z.x() << ' ' << z.y() << ' '
            << z.z() << ' ' << I(0, 0) << ' ' << I(0, 1) << ' ' << I(0, 2) << ' ' << I(1, 1) << ' ' << I(1, 2)
            << ' ' << I(2, 2) << '\n';
        break;
      case EdgeType::kPoseLandmark:
        out << "EDGE_SE2_XY " << vars[e.var0].id << ' ' << vars[e.var1].id << ' ' << z.x() << ' ' << z.y()
            << ' ' << I(0, 0) << ' ' << I(0, 1) << ' ' << I(1, 1) << '\n';
        break;
      case EdgeType::kPosePrior:
        out << "EDGE_PRIOR_SE2 " << vars[e.var0].id << ' ' << z.x() << ' ' << z.y() << ' ' << z.z() << ' '
            << I(0, 0) << ' ' << I(0, 1) << ' ' << I(0, 2) << ' ' << I(1, 1) << ' ' << I(1, 2) << ' ' << I(2, 2)
            << '\n';
        break;
      case EdgeType::kPointPrior:
        out << "EDGE_PRIOR_XY " << vars[e.var0].id << ' ' << z.x() << ' ' << z.y() << ' ' << I(0, 0) << ' '
            << I(0, 1) << ' ' << I(1, 1) << '\n';
        break;
    }
  }
  for (const Variable& v : vars) {
    if (v.fixed) out << "FIX " << v.id << '\n';
  }
}

void WriteG2o(const Graph& graph, const std::string& path) {
  std::ofstream f(path);
  if (!f) throw Error(path + ": cannot write graph file");
  WriteG2o(graph, f);
  if (!f) throw Error(path + ": write failed");
}

Graph ParseVictoriaPark(std::istream& in, const std::string& name) {
  const std::vector<Line> lines = ReadLines(in);
  Graph graph;
  for (const Line& l : lines) {
    const LineError err(name, l);
    const std::string& tag = l.tokens[0];
    if (tag == "ODOMETRY") {
      ExpectCount(l, err, 11, "i j dx dy dtheta and 6 covariance values");
      const int64_t i = ParseId(l.tokens[1], err, 1), j = ParseId(l.tokens[2], err, 2);
      if (i >= kVictoriaLandmarkIdOffset || j >= kVictoriaLandmarkIdOffset) err.Fail("pose id too large");
      const auto v = Numbers(l, err, 3);
      const Eigen::Matrix3d cov = Upper3(v[3], v[4], v[5], v[6], v[7], v[8]);
      CheckInformation(cov, 3, err, "covariance");
      const SE2 z(v[0], v[1], v[2]);
      if (graph.VariableIndex(i) < 0) {
        if (graph.num_poses() != 0) err.Fail("pose " + std::to_string(i) + " used before any odometry reached it");
        graph.AddPose(i, SE2());
      }
      if (graph.VariableIndex(j) < 0) graph.AddPose(j, graph.variables()[graph.VariableIndex(i)].pose() * z);
      if (i == j) err.Fail("odometry connects pose " + std::to_string(i) + " to itself");
      graph.AddOdometryEdge(i, j, z, cov.inverse());
    } else if (tag == "LANDMARK") {
      ExpectCount(l, err, 7, "i j x y and 3 covariance values");
      const int64_t i = ParseId(l.tokens[1], err, 1), j = ParseId(l.tokens[2], err, 2);
      if (j >= kVictoriaLandmarkIdOffset) err.Fail("landmark id too large");
      const auto v = Numbers(l, err, 3);
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      cov.topLeftCorner<2, 2>() = Upper2(v[2], v[3], v[4]);
      CheckInformation(cov, 2, err, "covariance");
      const int pi = graph.VariableIndex(i);
      if (pi < 0) err.Fail("landmark seen from pose " + std::to_string(i) + " before odometry reached it");
      const Eigen::Vector2d z(v[0], v[1]);
      const int64_t lid = kVictoriaLandmarkIdOffset + j;
      if (graph.VariableIndex(lid) < 0) graph.AddPoint(lid, graph.variables()[pi].pose() * z);
      graph.AddPoseLandmarkEdge(i, lid, z, cov.topLeftCorner<2, 2>().inverse());
    } else {
      err.Fail("unknown tag (expected ODOMETRY or LANDMARK)");
    }
  }
  return graph;
}

Graph ReadVictoriaPark(const std::string& path) {
  std::ifstream f = Open(path);
  return ParseVictoriaPark(f, path);
}

Graph ReadGraphFile(const std::string& path) {
  std::ifstream f = Open(path);
  std::string tag;
  f >> tag;
  if (tag == "ODOMETRY" || tag == "LANDMARK") return ReadVictoriaPark(path);
  return ReadG2o(path);
}

}  // namespace maploc::graph
