#pragma once
// A rendered street-like stereo scene with known geometry for the vo tests.
#include <cmath>
#include <random>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "maploc/vo/camera_model.hpp"

namespace maploc::vo::test {

inline CameraModel SynthCamera() {
  CameraModel c;
  c.fx = c.fy = 400;
  c.cx = 319.5;
  c.cy = 159.5;
  c.baseline_m = 0.5;
  c.width = 640;
  c.height = 320;
  return c;
}

// A street-like box: ground 1.6 m below the camera, walls 5 m left and right, a far wall at 40 m,
// all covered by 0.25 m cells of random grey values (sharp corners for FAST and LK).
inline uint8_t Texture(double a, double b, int plane) {
  const long ia = static_cast<long>(std::floor(a / 0.25)), ib = static_cast<long>(std::floor(b / 0.25));
  uint32_t h = static_cast<uint32_t>(ia * 73856093L) ^ static_cast<uint32_t>(ib * 19349663L) ^
               static_cast<uint32_t>(plane * 83492791L);
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return static_cast<uint8_t>(30 + h % 200);
}

inline double Shade(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double best = 1e9, value = 0;
  auto hit = [&](double t, double a, double b, int plane) {
    if (t > 0.1 && t < best) {
      best = t;
      value = Texture(a, b, plane);
    }
  };
  if (d.y() > 1e-9) { const double t = (1.6 - o.y()) / d.y(); const auto p = o + t * d; hit(t, p.x(), p.z(), 0); }
  if (d.x() < -1e-9) { const double t = (-5 - o.x()) / d.x(); const auto p = o + t * d; hit(t, p.z(), p.y(), 1); }
  if (d.x() > 1e-9) { const double t = (5 - o.x()) / d.x(); const auto p = o + t * d; hit(t, p.z(), p.y(), 2); }
  if (d.z() > 1e-9) { const double t = (40 - o.z()) / d.z(); const auto p = o + t * d; hit(t, p.x(), p.y(), 3); }
  if (d.y() < -1e-9) { const double t = (-4 - o.y()) / d.y(); const auto p = o + t * d; hit(t, p.x(), p.z(), 4); }
  return value;
}

// Renders the left (right = false) or right camera of a rig whose left camera is at T_world_cam,
// 2 x 2 supersampled, plus Gaussian noise of sigma grey levels.
inline cv::Mat Render(const CameraModel& c, const Eigen::Isometry3d& T_world_cam, bool right, double sigma, unsigned seed) {
  cv::Mat img(c.height, c.width, CV_8UC1);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, sigma);
  const Eigen::Vector3d o = T_world_cam * Eigen::Vector3d(right ? c.baseline_m : 0.0, 0, 0);
  for (int v = 0; v < c.height; ++v)
    for (int u = 0; u < c.width; ++u) {
      double acc = 0;
      for (int s = 0; s < 4; ++s) {
        const double uu = u - 0.25 + 0.5 * (s % 2), vv = v - 0.25 + 0.5 * (s / 2);
        const Eigen::Vector3d d = T_world_cam.linear() * Eigen::Vector3d((uu - c.cx) / c.fx, (vv - c.cy) / c.fy, 1.0);
        acc += Shade(o, d);
      }
      img.at<uint8_t>(v, u) = cv::saturate_cast<uint8_t>(acc / 4 + n(rng));
    }
  return img;
}

inline Eigen::Isometry3d Motion1() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.05, 0.0, 1.0);
  T.linear() = Eigen::AngleAxisd(-2.0 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();  // left turn
  return T;
}


}  // namespace maploc::vo::test
