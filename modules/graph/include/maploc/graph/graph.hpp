#pragma once
// A 2-D SLAM factor graph (paper B, §III.D-E): SE(2) vehicle poses and R^2 landmarks as
// variables; odometry (eq. 9), pose-landmark (eq. 10), global pose prior (eq. 11) and
// landmark-to-map-feature (eq. 12) edges. Pure data: no solver state, no LCM, no files.
//
// Every edge contributes rho(e^T Omega e) to the cost (chi2 = sum e^T Omega e, no 1/2, the
// g2o convention), with rho a robust kernel (algorithms.md §5.3).
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/se2.hpp"

namespace maploc::graph {

enum class VariableType : int8_t { kPose = 0, kPoint = 1 };

/// Tangent dimension of a variable: 3 for (x, y, theta), 2 for (x, y).
inline int Dim(VariableType t) { return t == VariableType::kPose ? 3 : 2; }

struct Variable {
  VariableType type = VariableType::kPose;
  int64_t id = 0;
  bool fixed = false;     // fixed variables get no column in H; they enter through residuals only
  Eigen::Vector3d value;  // pose: (x [m], y [m], theta [rad]); point: (x [m], y [m], unused 0)

  SE2 pose() const {  // value.z() is kept wrapped, so no re-wrap
    SE2 T;
    T.x = value.x();
    T.y = value.y();
    T.theta = value.z();
    return T;
  }
  Eigen::Vector2d point() const { return value.head<2>(); }
};

enum class KernelType : int8_t { kNone = 0, kHuber = 1, kCauchy = 2, kDcs = 3 };

/// Robust kernel on s = e^T Omega e (IRLS weights, algorithms.md §5.3).
struct RobustKernel {
  KernelType type = KernelType::kNone;
  /// Huber/Cauchy: threshold delta on sqrt(s) [-]; DCS: Phi on s [-]. Typical delta:
  /// sqrt(chi2_{dof,0.95}) = 2.45 (dof 2), 2.80 (dof 3); DCS Phi = 1 (Agarwal et al. 2013).
  double delta = 1.0;

  /// Robust cost rho(s).
  double Rho(double s) const;
  /// IRLS weight W = rho'(s) (DCS: sc^2 with sc = min(1, 2 Phi / (Phi + s))).
  double Weight(double s) const;

  static RobustKernel None() { return {}; }
  static RobustKernel Huber(double d) { return {KernelType::kHuber, d}; }
  static RobustKernel Cauchy(double d) { return {KernelType::kCauchy, d}; }
  static RobustKernel Dcs(double phi) { return {KernelType::kDcs, phi}; }
};

/// Parses "none", "huber", "cauchy", "dcs" (throws maploc::Error otherwise).
KernelType ParseKernelType(const std::string& name);
const char* KernelName(KernelType t);

enum class EdgeType : int8_t {
  kOdometry = 0,      // pose-pose T_i^-1 T_j vs z (g2o EDGE_SE2), eq. (9)
  kPoseLandmark = 1,  // landmark in the frame of pose i vs z (g2o EDGE_SE2_XY), eq. (10)
  kPosePrior = 2,     // unary global pose (MCL) vs z, eq. (11)
  kPointPrior = 3,    // unary landmark vs map feature z, eq. (12)
};

/// Residual dimension of an edge type.
inline int ErrorDim(EdgeType t) {
  return (t == EdgeType::kOdometry || t == EdgeType::kPosePrior) ? 3 : 2;
}

struct Edge {
  EdgeType type = EdgeType::kOdometry;
  int var0 = -1;                // index into Graph::variables() (the pose for pose-landmark)
  int var1 = -1;                // second variable, -1 for unary edges
  Eigen::Vector3d measurement;  // SE(2) as (x, y, theta) or point as (x, y, 0)
  Eigen::Matrix3d information;  // inverse covariance; the top-left ErrorDim x ErrorDim block is used
  RobustKernel kernel;
  double cos_z = 1.0, sin_z = 0.0;  // of measurement.z(), cached for the odometry error
};

/// Checks that an n x n information matrix (top-left block of m) is finite, symmetric and
/// positive definite; on failure writes the reason to *why.
bool ValidateInformation(const Eigen::Matrix3d& m, int n, std::string* why);

class Graph {
 public:
  /// Adding throws maploc::Error on a duplicate id, an unknown id, a wrong variable type,
  /// a non-finite value or an information matrix that is not symmetric positive definite.
  /// Each returns the index of the new variable / edge.
  int AddPose(int64_t id, const SE2& T_map_pose, bool fixed = false);
  int AddPoint(int64_t id, const Eigen::Vector2d& p_map, bool fixed = false);
  int AddOdometryEdge(int64_t from_id, int64_t to_id, const SE2& T_from_to,
                      const Eigen::Matrix3d& information, RobustKernel kernel = {});
  int AddPoseLandmarkEdge(int64_t pose_id, int64_t point_id, const Eigen::Vector2d& p_pose_point,
                          const Eigen::Matrix2d& information, RobustKernel kernel = {});
  int AddPosePrior(int64_t pose_id, const SE2& T_map_pose, const Eigen::Matrix3d& information,
                   RobustKernel kernel = {});
  int AddPointPrior(int64_t point_id, const Eigen::Vector2d& p_map_feature,
                    const Eigen::Matrix2d& information, RobustKernel kernel = {});

  /// Removes everything; the structure version keeps counting (a solver never mistakes the
  /// new graph for the old pattern).
  void Clear() {
    variables_.clear();
    edges_.clear();
    index_of_id_.clear();
    num_poses_ = 0;
    ++structure_version_;
  }

  /// Fixing or freeing a variable changes the sparsity pattern (structure_version()).
  void SetFixed(int64_t id, bool fixed);
  /// Changes an edge's measurement / information / kernel (the pattern stays).
  void UpdateEdge(int edge_index, const Eigen::Vector3d& measurement,
                  const Eigen::Matrix3d& information, RobustKernel kernel);

  /// -1 when the id is unknown.
  int VariableIndex(int64_t id) const;
  const std::vector<Variable>& variables() const { return variables_; }
  std::vector<Variable>& mutable_variables() { return variables_; }
  const std::vector<Edge>& edges() const { return edges_; }
  int num_poses() const { return num_poses_; }
  int num_points() const { return static_cast<int>(variables_.size()) - num_poses_; }

  /// Incremented whenever variables, edges or fixed flags change: the solver re-runs the
  /// symbolic analysis only when this changed (algorithms.md §5.4).
  uint64_t structure_version() const { return structure_version_; }

  /// sum e^T Omega e over all edges (no kernel) and sum rho(e^T Omega e) (with kernels).
  double Chi2() const;
  double RobustCost() const;
  /// Both in one pass over the edges.
  void Costs(double* chi2, double* robust_cost) const;
  /// e^T Omega e of one edge at the current values.
  double EdgeChi2(int edge_index) const;

 private:
  int AddVariable(VariableType type, int64_t id, const Eigen::Vector3d& value, bool fixed);
  int Require(int64_t id, VariableType type, const char* what) const;
  int AddEdge(Edge e);

  std::vector<Variable> variables_;
  std::vector<Edge> edges_;
  std::unordered_map<int64_t, int> index_of_id_;
  int num_poses_ = 0;
  uint64_t structure_version_ = 0;
};

/// Residual of one edge at the graph's current values (dimension ErrorDim(edge.type)).
Eigen::Vector3d EdgeError(const Graph& graph, const Edge& edge);

}  // namespace maploc::graph
