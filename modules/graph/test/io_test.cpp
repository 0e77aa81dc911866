#include <sstream>

#include <Eigen/LU>
#include <catch2/catch.hpp>

#include "maploc/common/error.hpp"
#include "maploc/graph/io.hpp"

using namespace maploc;
using namespace maploc::graph;

TEST_CASE("g2o write then read reproduces the graph", "[graph][io]") {
  Graph g;
  g.AddPose(0, SE2(0.1, -0.2, 0.3));
  g.AddPose(5, SE2(1.123456789012345, 2, -3.1));
  g.AddPoint(7, Eigen::Vector2d(4.5, -6.25));
  Eigen::Matrix3d info;
  info << 10, 1, 0.5, 1, 20, 0.25, 0.5, 0.25, 30;
  g.AddOdometryEdge(0, 5, SE2(1, 2, 0.5), info);
  Eigen::Matrix2d i2;
  i2 << 3, 0.5, 0.5, 4;
  g.AddPoseLandmarkEdge(5, 7, Eigen::Vector2d(0.5, 0.7), i2);
  g.AddPosePrior(0, SE2(0, 0, 0), info);
  g.AddPointPrior(7, Eigen::Vector2d(4, -6), i2);
  g.SetFixed(5, true);
  std::stringstream ss;
  WriteG2o(g, ss);
  const Graph r = ParseG2o(ss, "roundtrip");
  REQUIRE(r.variables().size() == g.variables().size());
  REQUIRE(r.edges().size() == g.edges().size());
  for (size_t i = 0; i < g.variables().size(); ++i) {
    REQUIRE(r.variables()[i].id == g.variables()[i].id);
    REQUIRE(r.variables()[i].type == g.variables()[i].type);
    REQUIRE(r.variables()[i].fixed == g.variables()[i].fixed);
    REQUIRE(r.variables()[i].value == g.variables()[i].value);  // 17 digits round-trip exactly
  }
  for (size_t k = 0; k < g.edges().size(); ++k) {
    REQUIRE(r.edges()[k].type == g.edges()[k].type);
    REQUIRE(r.edges()[k].measurement == g.edges()[k].measurement);
    REQUIRE(r.edges()[k].information == g.edges()[k].information);
  }
  REQUIRE(r.Chi2() == Approx(g.Chi2()));
}

TEST_CASE("g2o vertices may follow the edges that use them", "[graph][io]") {
  std::istringstream in("EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nVERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nFIX 0\n");
  const Graph g = ParseG2o(in, "order");
  REQUIRE(g.edges().size() == 1);
  REQUIRE(g.variables()[g.VariableIndex(0)].fixed);
  REQUIRE(g.Chi2() == 0.0);
}

TEST_CASE("TORO EDGE2 lines use their own information order", "[graph][io]") {
  // EDGE2 i j dx dy dth I11 I12 I22 I33 I13 I23
  std::istringstream in("VERTEX2 0 0 0 0\nVERTEX2 1 1 0 0\nEDGE2 0 1 1 0 0 1 0.1 2 3 0.2 0.3\n");
  const Graph g = ParseG2o(in, "toro");
  const Eigen::Matrix3d& I = g.edges()[0].information;
  REQUIRE(I(0, 0) == 1);
  REQUIRE(I(0, 1) == 0.1);
  REQUIRE(I(1, 1) == 2);
  REQUIRE(I(2, 2) == 3);
  REQUIRE(I(0, 2) == 0.2);
  REQUIRE(I(1, 2) == 0.3);
}

TEST_CASE("Malformed g2o lines give an error with file and line", "[graph][io]") {
  const std::string head = "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nVERTEX_XY 2 1 1\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"EDGE_SE2 0 1 1 0 0 1 0 0 1 0\n", "bad.g2o:4: EDGE_SE2: expected 11 values"},
      {"EDGE_SE2 0 1 1 0 zero 1 0 0 1 0 1\n", "bad.g2o:4: EDGE_SE2: field 5 'zero' is not a finite number"},
      {"EDGE_SE2 0 1 1 0 0 1 0 0 1 0 -1\n", "bad.g2o:4: EDGE_SE2: information matrix is not positive definite"},
      {"EDGE_SE2 0 1 1 0 0 1 1 1 1 1 1\n", "bad.g2o:4: EDGE_SE2: information matrix is not positive definite"},
      {"EDGE_SE2_XY 0 2 1 1 1 2 1\n", "bad.g2o:4: EDGE_SE2_XY: information matrix is not positive definite"},
      {"EDGE_SE2 0 9 1 0 0 1 0 0 1 0 1\n", "bad.g2o:4: EDGE_SE2: refers to undeclared vertex 9"},
      {"EDGE_SE2 0 2 1 0 0 1 0 0 1 0 1\n", "bad.g2o:4: EDGE_SE2: vertex 2 must be a VERTEX_SE2"},
      {"EDGE_SE2 -1 1 1 0 0 1 0 0 1 0 1\n", "bad.g2o:4: EDGE_SE2: field 1 '-1' is not a non-negative integer id"},
      {"VERTEX_SE2 1 0 0 0\n", "bad.g2o:4: VERTEX_SE2: duplicate variable id 1"},
      {"VERTEX_SE2 3 0 nan 0\n", "bad.g2o:4: VERTEX_SE2: field 3 'nan' is not a finite number"},
      {"VERTEX_XY 3 0\n", "bad.g2o:4: VERTEX_XY: expected 3 values"},
      {"EDGE_SE3:QUAT 0 1\n", "bad.g2o:4: EDGE_SE3:QUAT: unknown tag"},
      {"FIX 12\n", "bad.g2o:4: FIX: fixes undeclared vertex 12"},
  };
  for (const auto& [line, message] : cases) {
    std::istringstream in(head + line);
    INFO(line);
    REQUIRE_THROWS_WITH(ParseG2o(in, "bad.g2o"), Catch::StartsWith(message));
  }
  REQUIRE_THROWS_WITH(ReadG2o("/nonexistent/x.g2o"), Catch::Contains("/nonexistent/x.g2o: cannot open"));
}

TEST_CASE("Victoria Park text: covariances become information, odometry chains the start", "[graph][io]") {
  std::istringstream in(
      "ODOMETRY 0 1 1.0 0.0 0.5 0.01 0 0 0.04 0 0.0025\n"
      "LANDMARK 1 7 2.0 1.0 0.25 0.05 0.5\n"
      "ODOMETRY 1 3 1.0 0.0 0.0 0.01 0 0 0.01 0 0.01\n"
      "LANDMARK 3 7 1.0 1.5 0.25 0 0.25\n");
  const Graph g = ParseVictoriaPark(in, "vp.txt");
  REQUIRE(g.num_poses() == 3);
  REQUIRE(g.num_points() == 1);
  const Eigen::Vector3d x3 = g.variables()[g.VariableIndex(3)].value;
  const SE2 expect = SE2(1, 0, 0.5) * SE2(1, 0, 0);
  REQUIRE(x3.isApprox(expect.vector(), 1e-12));
  const int l = g.VariableIndex(kVictoriaLandmarkIdOffset + 7);
  REQUIRE(l >= 0);
  REQUIRE(g.variables()[l].value.head<2>().isApprox(SE2(1, 0, 0.5) * Eigen::Vector2d(2, 1), 1e-12));
  // Information = covariance^-1.
  REQUIRE(g.edges()[0].information(0, 0) == Approx(100.0));
  REQUIRE(g.edges()[0].information(1, 1) == Approx(25.0));
  REQUIRE(g.edges()[0].information(2, 2) == Approx(400.0));
  Eigen::Matrix2d c;
  c << 0.25, 0.05, 0.05, 0.5;
  REQUIRE((g.edges()[1].information.topLeftCorner<2, 2>() - c.inverse()).norm() < 1e-9);
  // Odometry edges are exact at the chained start; only the second landmark sighting disagrees.
  REQUIRE(g.EdgeChi2(0) < 1e-20);
  REQUIRE(g.EdgeChi2(2) < 1e-20);
}

TEST_CASE("Malformed Victoria Park lines give an error with file and line", "[graph][io]") {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"ODOMETRY 0 1 1 0 0 0.01 0 0 -0.04 0 0.01\n", "vp.txt:1: ODOMETRY: covariance matrix is not positive definite"},
      {"ODOMETRY 0 1 1 0 0 0.01 0 0 0.04 0\n", "vp.txt:1: ODOMETRY: expected 11 values"},
      {"ODOMETRY 0 1 1 0 0 0.01 0 0 0.04 0 0.01\nLANDMARK 5 1 1 1 0.1 0 0.1\n",
       "vp.txt:2: LANDMARK: landmark seen from pose 5 before odometry reached it"},
      {"ODOMETRY 0 1 1 0 0 0.01 0 0 0.04 0 0.01\nLANDMARK 1 1 1 1 0.1 0.2 0.1\n",
       "vp.txt:2: LANDMARK: covariance matrix is not positive definite"},
      {"VERTEX_SE2 0 0 0 0\n", "vp.txt:1: VERTEX_SE2: unknown tag"},
  };
  for (const auto& [text, message] : cases) {
    std::istringstream in(text);
    INFO(text);
    REQUIRE_THROWS_WITH(ParseVictoriaPark(in, "vp.txt"), Catch::StartsWith(message));
  }
}
