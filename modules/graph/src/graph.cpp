#include "maploc/graph/graph.hpp"

#include <cmath>
#include <sstream>

#include <Eigen/Cholesky>

#include "maploc/common/error.hpp"
#include "maploc/graph/edges.hpp"

namespace maploc::graph {

double RobustKernel::Rho(double s) const {
  switch (type) {
    case KernelType::kNone:
      return s;
    case KernelType::kHuber: {
      const double d2 = delta * delta;
      return s <= d2 ? s : 2.0 * delta * std::sqrt(s) - d2;
    }
    case KernelType::kCauchy: {
      const double d2 = delta * delta;
      return d2 * std::log1p(s / d2);
    }
    case KernelType::kDcs: {
      // Agarwal et al. (ICRA 2013) eq. (14): the edge is scaled by sc, its cost by sc^2.
      const double sc = std::min(1.0, 2.0 * delta / (delta + s));
      return sc * sc * s;
    }
  }
  return s;
}

double RobustKernel::Weight(double s) const {
  switch (type) {
    case KernelType::kNone:
      return 1.0;
    case KernelType::kHuber:
      return s <= delta * delta ? 1.0 : delta / std::sqrt(s);
    case KernelType::kCauchy:
      return 1.0 / (1.0 + s / (delta * delta));
    case KernelType::kDcs: {
      const double sc = std::min(1.0, 2.0 * delta / (delta + s));
      return sc * sc;
    }
  }
  return 1.0;
}

KernelType ParseKernelType(const std::string& name) {
  if (name == "none") return KernelType::kNone;
  if (name == "huber") return KernelType::kHuber;
  if (name == "cauchy") return KernelType::kCauchy;
  if (name == "dcs") return KernelType::kDcs;
  throw Error("robust kernel '" + name + "': expected none, huber, cauchy or dcs");
}

const char* KernelName(KernelType t) {
  switch (t) {
    case KernelType::kNone: return "none";
    case KernelType::kHuber: return "huber";
    case KernelType::kCauchy: return "cauchy";
    case KernelType::kDcs: return "dcs";
  }
  return "?";
}

bool ValidateInformation(const Eigen::Matrix3d& m3, int n, std::string* why) {
  const Eigen::MatrixXd m = m3.topLeftCorner(n, n);
  if (!m.allFinite()) {
    if (why) *why = "information matrix has a non-finite entry";
    return false;
  }
  const double scale = m.cwiseAbs().maxCoeff();
  if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-9 * std::max(scale, 1.0)) {
    if (why) *why = "information matrix is not symmetric";
    return false;
  }
  Eigen::LLT<Eigen::MatrixXd> llt(m);
  // LLT alone accepts matrices that are PD only up to round-off; require a clear margin.
  if (llt.info() != Eigen::Success || llt.matrixL().toDenseMatrix().diagonal().minCoeff() <= 0.0 ||
      m.diagonal().minCoeff() <= 1e-12 * std::max(scale, 1e-300)) {
    std::ostringstream os;
    os << "information matrix is not positive definite (diagonal";
    for (int i = 0; i < n; ++i) os << ' ' << m(i, i);
    os << ")";
    if (why) *why = os.str();
    return false;
  }
  return true;
}

int Graph::AddVariable(VariableType type, int64_t id, const Eigen::Vector3d& value, bool fixed) {
  if (index_of_id_.count(id) != 0) {
    throw Error("graph: duplicate variable id " + std::to_string(id));
  }
  if (!value.allFinite()) throw Error("graph: variable " + std::to_string(id) + " is not finite");
  Variable v;
  v.type = type;
  v.id = id;
  v.fixed = fixed;
  v.value = value;
  variables_.push_back(v);
  const int index = static_cast<int>(variables_.size()) - 1;
  index_of_id_[id] = index;
  if (type == VariableType::kPose) ++num_poses_;
  ++structure_version_;
  return index;
}

int Graph::AddPose(int64_t id, const SE2& T, bool fixed) {
  return AddVariable(VariableType::kPose, id, Eigen::Vector3d(T.x, T.y, WrapAngle(T.theta)), fixed);
}

int Graph::AddPoint(int64_t id, const Eigen::Vector2d& p, bool fixed) {
  return AddVariable(VariableType::kPoint, id, Eigen::Vector3d(p.x(), p.y(), 0.0), fixed);
}

int Graph::VariableIndex(int64_t id) const {
  const auto it = index_of_id_.find(id);
  return it == index_of_id_.end() ? -1 : it->second;
}

int Graph::Require(int64_t id, VariableType type, const char* what) const {
  const int i = VariableIndex(id);
  if (i < 0) throw Error(std::string("graph: ") + what + " refers to unknown variable " + std::to_string(id));
  if (variables_[i].type != type) {
    throw Error(std::string("graph: ") + what + " expects variable " + std::to_string(id) + " to be a " +
                (type == VariableType::kPose ? "pose" : "point"));
  }
  return i;
}

int Graph::AddEdge(Edge e) {
  std::string why;
  if (!e.measurement.allFinite()) throw Error("graph: edge measurement is not finite");
  if (!ValidateInformation(e.information, ErrorDim(e.type), &why)) throw Error("graph: " + why);
  if (!(e.kernel.delta > 0.0) || !std::isfinite(e.kernel.delta)) {
    throw Error("graph: robust kernel delta must be positive and finite");
  }
  if (!(e.measurement.z() > -M_PI && e.measurement.z() <= M_PI)) e.measurement.z() = WrapAngle(e.measurement.z());
  e.cos_z = std::cos(e.measurement.z());
  e.sin_z = std::sin(e.measurement.z());
  edges_.push_back(e);
  ++structure_version_;
  return static_cast<int>(edges_.size()) - 1;
}

namespace {
Eigen::Matrix3d Embed2(const Eigen::Matrix2d& m) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Zero();
  r.topLeftCorner<2, 2>() = m;
  return r;
}
}  // namespace

int Graph::AddOdometryEdge(int64_t from, int64_t to, const SE2& z, const Eigen::Matrix3d& info,
                           RobustKernel k) {
  Edge e;
  e.type = EdgeType::kOdometry;
  e.var0 = Require(from, VariableType::kPose, "odometry edge");
  e.var1 = Require(to, VariableType::kPose, "odometry edge");
  if (e.var0 == e.var1) throw Error("graph: odometry edge connects pose " + std::to_string(from) + " to itself");
  e.measurement = z.vector();
  e.information = info;
  e.kernel = k;
  return AddEdge(e);
}

int Graph::AddPoseLandmarkEdge(int64_t pose_id, int64_t point_id, const Eigen::Vector2d& z,
                               const Eigen::Matrix2d& info, RobustKernel k) {
  Edge e;
  e.type = EdgeType::kPoseLandmark;
  e.var0 = Require(pose_id, VariableType::kPose, "pose-landmark edge");
  e.var1 = Require(point_id, VariableType::kPoint, "pose-landmark edge");
  e.measurement = Eigen::Vector3d(z.x(), z.y(), 0.0);
  e.information = Embed2(info);
  e.kernel = k;
  return AddEdge(e);
}

int Graph::AddPosePrior(int64_t pose_id, const SE2& z, const Eigen::Matrix3d& info, RobustKernel k) {
  Edge e;
  e.type = EdgeType::kPosePrior;
  e.var0 = Require(pose_id, VariableType::kPose, "pose prior");
  e.measurement = z.vector();
  e.information = info;
  e.kernel = k;
  return AddEdge(e);
}

int Graph::AddPointPrior(int64_t point_id, const Eigen::Vector2d& f, const Eigen::Matrix2d& info,
                         RobustKernel k) {
  Edge e;
  e.type = EdgeType::kPointPrior;
  e.var0 = Require(point_id, VariableType::kPoint, "point prior");
  e.measurement = Eigen::Vector3d(f.x(), f.y(), 0.0);
  e.information = Embed2(info);
  e.kernel = k;
  return AddEdge(e);
}

void Graph::SetFixed(int64_t id, bool fixed) {
  const int i = VariableIndex(id);
  if (i < 0) throw Error("graph: SetFixed of unknown variable " + std::to_string(id));
  if (variables_[i].fixed != fixed) {
    variables_[i].fixed = fixed;
    ++structure_version_;
  }
}

void Graph::UpdateEdge(int edge_index, const Eigen::Vector3d& z, const Eigen::Matrix3d& info,
                       RobustKernel kernel) {
  Edge& e = edges_.at(edge_index);
  std::string why;
  if (!ValidateInformation(info, ErrorDim(e.type), &why)) throw Error("graph: " + why);
  e.measurement = z;
  if (ErrorDim(e.type) == 3) {
    if (!(z.z() > -M_PI && z.z() <= M_PI)) e.measurement.z() = WrapAngle(z.z());
  } else {
    e.measurement.z() = 0.0;
  }
  e.cos_z = std::cos(e.measurement.z());
  e.sin_z = std::sin(e.measurement.z());
  e.information = info;
  e.kernel = kernel;
}

Eigen::Vector3d EdgeError(const Graph& g, const Edge& e) {
  const auto& v = g.variables();
  switch (e.type) {
    case EdgeType::kOdometry:
      return OdometryError(v[e.var0].pose(), v[e.var1].pose(),
                           UnwrappedSE2(e.measurement.x(), e.measurement.y(), e.measurement.z()), e.cos_z,
                           e.sin_z, nullptr, nullptr);
    case EdgeType::kPoseLandmark: {
      const Eigen::Vector2d r = PoseLandmarkError(v[e.var0].pose(), v[e.var1].point(),
                                                  e.measurement.head<2>(), nullptr, nullptr);
      return {r.x(), r.y(), 0.0};
    }
    case EdgeType::kPosePrior:
      return PosePriorError(v[e.var0].pose(),
                            UnwrappedSE2(e.measurement.x(), e.measurement.y(), e.measurement.z()), nullptr);
    case EdgeType::kPointPrior: {
      const Eigen::Vector2d r =
          PointPriorError(v[e.var0].point(), e.measurement.head<2>(), nullptr);
      return {r.x(), r.y(), 0.0};
    }
  }
  return Eigen::Vector3d::Zero();
}

double Graph::EdgeChi2(int edge_index) const {
  const Edge& e = edges_[edge_index];
  const Eigen::Vector3d r = EdgeError(*this, e);
  // Unused rows of 2-D edges are zero in r, so the 3x3 product equals the 2x2 one.
  return r.dot(e.information * r);
}

double Graph::Chi2() const {
  double sum = 0.0;
  for (size_t i = 0; i < edges_.size(); ++i) sum += EdgeChi2(static_cast<int>(i));
  return sum;
}

double Graph::RobustCost() const {
  double sum = 0.0;
  for (size_t i = 0; i < edges_.size(); ++i) sum += edges_[i].kernel.Rho(EdgeChi2(static_cast<int>(i)));
  return sum;
}

void Graph::Costs(double* chi2, double* robust_cost) const {
  double c = 0.0, r = 0.0;
  for (size_t i = 0; i < edges_.size(); ++i) {
    const double s = EdgeChi2(static_cast<int>(i));
    c += s;
    r += edges_[i].kernel.Rho(s);
  }
  *chi2 = c;
  *robust_cost = r;
}

}  // namespace maploc::graph
