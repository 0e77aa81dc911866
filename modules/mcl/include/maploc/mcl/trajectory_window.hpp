#pragma once
// The trajectory window of paper A's filter (road_mcl.hpp): the recent VO trajectory that every
// particle transforms into the map. It integrates the VO increments into the odometry frame,
// keeps a point every spacing_m of travel over the last length_m, and the place anchors (the VO
// pose at which a confident place match came, with the matched place). For the chamfer loop it
// gives the same points in the current body frame, q_k, and their first-order bend by a
// heading-rate bias beta, J_k = d q_k / d beta (see road_mcl.hpp). All positions are in VO units;
// lengths in metres use the caller's current scale estimate.
#include <cstddef>
#include <vector>

#include <Eigen/Core>

namespace maploc::mcl {

struct TrajectoryWindowSettings {
  double length_m = 100.0;         // matched trajectory length [m]
  double spacing_m = 1.0;          // spacing of the points [m]
  size_t max_points = 200;         // cap on the points [-]
  double lane_offset_m = 0.0;      // points shifted this far left of each past pose [m]
  size_t max_anchors = 64;         // cap of place anchors [-]
  double anchor_spacing_m = 15.0;  // travel between kept anchors [m]
  // Far window: beyond length_m the points are kept for far_length_m more, thinned to one per
  // far_spacing_m (0 = off). Sparser points weigh that part less in the mean chamfer cost.
  double far_length_m = 0.0;       // [m]
  double far_spacing_m = 5.0;      // [m]
};

class TrajectoryWindow {
 public:
  /// A confident place match: the VO pose when it came [VO units], the matched place [m, map]
  /// and the travel then [m]; weighed_once: the filter already weighed its cloud with it (the
  /// anchor then scores only the place hypotheses).
  struct PlaceAnchor {
    double odo_x, odo_y, x_m, y_m, travel_m;
    bool weighed_once = false;
  };

  explicit TrajectoryWindow(const TrajectoryWindowSettings& settings) : settings_(settings) {}

  /// Drops the points and anchors; the window restarts at the current pose.
  void Clear();
  /// Keeps only the points (and anchors) of the last length_m of travel, at least the newest one
  /// (the far window, if any, restarts from there).
  void KeepLast(double length_m);
  /// Integrates one VO increment [VO units, rad]; `scale` [m per VO unit] measures the travel.
  void Append(double dx, double dy, double dheading, double scale);
  /// Keeps a place match as an anchor at the current pose, at most one per anchor_spacing_m of
  /// its spacing class (0 or 1; the filter keeps matches far from its estimate in class 1, so an
  /// aliased one does not take the slot of the next correct one).
  /// Returns whether it was kept.
  bool AddAnchor(double x_m, double y_m, int spacing_class = 0);
  /// Marks the newest anchor as weighed once (PlaceAnchor::weighed_once).
  void MarkNewestAnchorWeighed() { if (!anchors_.empty()) anchors_.back().weighed_once = true; }
  /// Recomputes the body-frame points, bends and anchor positions (call when dirty()).
  void Rebuild(double scale);
  /// Replaces the body-frame points by `q_body` [VO units] (tests, benchmarks): a rigid window.
  void SetBody(const std::vector<Eigen::Vector2f>& q_body);
  bool dirty() const { return dirty_; }

  // Body frame, for the chamfer loop: points (the vehicle's own last) and d q / d beta.
  const std::vector<float>& qx() const { return qx_; }
  const std::vector<float>& qy() const { return qy_; }
  const std::vector<float>& jx() const { return jx_; }
  const std::vector<float>& jy() const { return jy_; }
  // Anchors: their VO positions in the body frame, their d q / d beta, and the matches.
  const std::vector<float>& ax() const { return ax_; }
  const std::vector<float>& ay() const { return ay_; }
  const std::vector<float>& ajx() const { return ajx_; }
  const std::vector<float>& ajy() const { return ajy_; }
  const std::vector<PlaceAnchor>& anchors() const { return anchors_; }

  // The integrated VO pose [VO units, rad]: the body frame of qx / qy in the odometry frame.
  double odo_x() const { return odo_x_; }
  double odo_y() const { return odo_y_; }
  double odo_h() const { return odo_h_; }
  double travel_m() const { return travel_m_; }            // distance driven since construction [m]
  double window_m() const { return window_m_; }            // length the points span [m]
  double since_update_m() const { return since_update_m_; }  // travel since MarkUpdated [m]
  void MarkUpdated() { since_update_m_ = 0.0; }

 private:
  // A point of the VO trajectory in the odometry frame; travel_m: travel_m_ when recorded.
  struct OdoPoint { double x, y, h, travel_m; };
  // Drops the points beyond the cap and the window (near and far), thins the far part, and
  // the anchors older than the oldest point.
  void Trim();

  TrajectoryWindowSettings settings_;
  std::vector<OdoPoint> points_;  // oldest first
  std::vector<PlaceAnchor> anchors_;  // oldest first
  std::vector<float> qx_, qy_;    // body frame
  std::vector<float> jx_, jy_;    // d q / d beta of each point [VO units * m]
  std::vector<float> ax_, ay_;    // anchors' VO positions in the body frame
  std::vector<float> ajx_, ajy_;  // d q / d beta at the anchors
  bool dirty_ = true;
  double odo_x_ = 0, odo_y_ = 0, odo_h_ = 0;  // integrated VO pose [VO units, rad]
  double since_point_m_ = 0, since_update_m_ = 0, window_m_ = 0;
  double travel_m_ = 0;
  double last_anchor_m_[2] = {-1e300, -1e300};  // travel at the last anchor of each spacing class
};

}  // namespace maploc::mcl
