#include "maploc/eval/trajectory_io.hpp"

#include <cmath>
#include <fstream>

#include <fmt/format.h>

#include "maploc/common/error.hpp"

namespace maploc::eval {
namespace {
std::ofstream OpenForWriting(const std::string& path, const char* what) {
  std::ofstream out(path);
  if (!out) throw Error(fmt::format("{}: cannot write the {} trajectory", path, what));
  return out;
}
}  // namespace

void WriteKittiTrajectory(const std::string& path, const Trajectory& t) {
  std::ofstream out = OpenForWriting(path, "KITTI");
  for (const auto& T : t) {
    const auto& M = T.matrix();
    out << fmt::format("{:.9e} {:.9e} {:.9e} {:.9e} {:.9e} {:.9e} {:.9e} {:.9e} {:.9e} {:.9e} {:.9e} {:.9e}\n", M(0, 0),
                       M(0, 1), M(0, 2), M(0, 3), M(1, 0), M(1, 1), M(1, 2), M(1, 3), M(2, 0), M(2, 1), M(2, 2), M(2, 3));
  }
}

void WriteTumTrajectory(const std::string& path, const std::vector<double>& times_s, const Trajectory& t) {
  std::ofstream out = OpenForWriting(path, "TUM");
  for (size_t i = 0; i < t.size(); ++i) {
    const Eigen::Quaterniond q(t[i].linear());
    const auto& p = t[i].translation();
    out << fmt::format("{:.6f} {:.6f} {:.6f} {:.6f} {:.9f} {:.9f} {:.9f} {:.9f}\n", i < times_s.size() ? times_s[i] : 0.1 * i,
                       p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w());
  }
}

void WriteTumTrajectory(const std::string& path, const std::vector<double>& times_s, const std::vector<SE2>& poses,
                        const std::vector<bool>* valid) {
  std::ofstream out = OpenForWriting(path, "TUM");
  for (size_t i = 0; i < poses.size(); ++i) {
    if (valid && !(*valid)[i]) continue;
    const double h = poses[i].theta;
    out << fmt::format("{:.6f} {:.4f} {:.4f} 0 0 0 {:.8f} {:.8f}\n", times_s[i], poses[i].x, poses[i].y,
                       std::sin(h / 2), std::cos(h / 2));
  }
}

}  // namespace maploc::eval
