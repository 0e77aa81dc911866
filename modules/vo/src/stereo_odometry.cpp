#include "maploc/vo/stereo_odometry.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>

#include <opencv2/features2d.hpp>
#include <opencv2/video/tracking.hpp>

#include "maploc/common/error.hpp"
#include "maploc/common/stopwatch.hpp"

namespace maploc::vo {
const char* StatusName(Status s) {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kDegraded: return "degraded";
    case Status::kLost: return "lost";
  }
  return "?";
}

bool StereoParams::Validate(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (bucket_px < 8) return fail("bucket_px must be >= 8");
  if (max_per_bucket < 1) return fail("max_per_bucket must be >= 1");
  if (klt_window < 5 || klt_window % 2 == 0) return fail("klt_window must be odd and >= 5");
  if (klt_levels < 0 || klt_levels > 6 || stereo_levels < 0 || stereo_levels > 6 || tracked_stereo_levels < 0 ||
      tracked_stereo_levels > 6)
    return fail("klt_levels/stereo_levels must be in [0, 6]");
  if (fusion_frames < 1) return fail("fusion_frames must be >= 1");
  if (ransac_iterations < 1) return fail("ransac_iterations must be >= 1");
  if (!(inlier_threshold_px > 0)) return fail("inlier_threshold_px must be > 0");
  if (min_inliers < 3) return fail("min_inliers must be >= 3 (the minimal set)");
  if (!(min_disparity_px > 0) || !(max_disparity_px > min_disparity_px))
    return fail("need 0 < min_disparity_px < max_disparity_px");
  return true;
}

StereoOdometry::StereoOdometry(const CameraModel& camera, const StereoParams& params)
    : camera_(camera), params_(params), rng_(params.seed) {
  std::string err;
  if (!camera_.Validate(&err)) throw Error("vo camera model: " + err);
  if (!params_.Validate(&err)) throw Error("vo stereo params: " + err);
}

void StereoOdometry::Reset() {
  have_prev_ = false;
  prev_pyr_.clear();
  prev_left_.clear();
  prev_X_.clear();
  prev_count_.clear();
  velocity_ = Eigen::Isometry3d::Identity();
}

void DetectBucketed(const cv::Mat& left, const StereoParams& params_, std::vector<cv::Point2f>* pts,
                    const cv::Mat& half) {
  const int b = params_.bucket_px, cols = (left.cols + b - 1) / b, rows = (left.rows + b - 1) / b;
  std::vector<int> count(cols * rows, 0);
  // Occupancy at the minimum feature distance: a new corner needs its cell and the 8 around free.
  const int d = std::max(1, params_.min_feature_distance_px);
  const int oc = left.cols / d + 2, orows = left.rows / d + 2;
  std::vector<uint8_t> occ(oc * orows, 0);
  auto mark = [&](const cv::Point2f& p) {
    const int cx = static_cast<int>(p.x) / d + 1, cy = static_cast<int>(p.y) / d + 1;
    if (cx < 1 || cy < 1 || cx >= oc - 1 || cy >= orows - 1) return;
    occ[cy * oc + cx] = 1;
  };
  for (const auto& p : *pts) {
    const int bx = std::clamp(static_cast<int>(p.x) / b, 0, cols - 1);
    const int by = std::clamp(static_cast<int>(p.y) / b, 0, rows - 1);
    ++count[by * cols + bx];
    mark(p);
  }
  std::vector<cv::KeyPoint> kps;
  if (!half.empty()) {
    // Corners of the half-resolution image (4x fewer pixels): LK tracks the patch, not the
    // corner, so a 1 px (full-resolution) location offset costs nothing downstream.
    cv::FAST(half, kps, params_.fast_threshold, true);
    for (auto& kp : kps) kp.pt = kp.pt * 2.0f + cv::Point2f(0.5f, 0.5f);
  } else {
    cv::FAST(left, kps, params_.fast_threshold, true);
  }
  // Counting sort of the corners by bucket, then strongest-first within each bucket: O(n) plus
  // small per-bucket sorts instead of one global sort of thousands of corners.
  const int border = params_.border_px;
  const int nb = cols * rows;
  std::vector<int> start(nb + 1, 0), order(kps.size());
  std::vector<int> bucket_of(kps.size(), -1);
  for (size_t i = 0; i < kps.size(); ++i) {
    const auto& p = kps[i].pt;
    if (p.x < border || p.y < border || p.x >= left.cols - border || p.y >= left.rows - border) continue;
    const int bi = (static_cast<int>(p.y) / b) * cols + static_cast<int>(p.x) / b;
    if (count[bi] >= params_.max_per_bucket) continue;
    bucket_of[i] = bi;
    ++start[bi + 1];
  }
  for (int i = 0; i < nb; ++i) start[i + 1] += start[i];
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (size_t i = 0; i < kps.size(); ++i)
    if (bucket_of[i] >= 0) order[fill[bucket_of[i]]++] = static_cast<int>(i);
  for (int bi = 0; bi < nb; ++bi) {
    auto first = order.begin() + start[bi], last = order.begin() + start[bi + 1];
    std::sort(first, last, [&](int a, int c) { return kps[a].response > kps[c].response; });
    for (auto it = first; it != last && count[bi] < params_.max_per_bucket; ++it) {
      const auto& p = kps[*it].pt;
      const int cx = static_cast<int>(p.x) / d + 1, cy = static_cast<int>(p.y) / d + 1;
      bool free = true;
      for (int dy = -1; dy <= 1 && free; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (occ[(cy + dy) * oc + cx + dx]) { free = false; break; }
      if (!free) continue;
      ++count[bi];
      occ[cy * oc + cx] = 1;
      pts->push_back(p);
    }
  }
}

bool EstimateMotionRansac(const CameraModel& camera_, const std::vector<StereoObservation>& obs,
                          const Eigen::Isometry3d& T_guess, const StereoParams& params_, std::mt19937* rng,
                          std::vector<int>* inliers, PoseSolverResult* final_result) {
  const int n = static_cast<int>(obs.size());
  if (n < 3) return false;
  const double thr2 = params_.inlier_threshold_px * params_.inlier_threshold_px;
  std::vector<int> best, cur;
  best.reserve(n);
  cur.reserve(n);
  auto score = [&](const Eigen::Isometry3d& Tm, std::vector<int>* in) {
    in->clear();
    const Eigen::Matrix3d Rt = Tm.linear().transpose();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d Xc = Rt * (obs[i].X_prev - Tm.translation());
      if (Xc.z() < 0.1) continue;
      if ((ProjectStereo(camera_, Xc) - obs[i].z).squaredNorm() < thr2) in->push_back(i);
    }
  };
  // The prediction itself is hypothesis 0: on smooth driving it is often already the consensus.
  score(T_guess, &best);
  Eigen::Isometry3d T_best = T_guess;
  std::uniform_int_distribution<int> pick(0, n - 1);
  int needed = params_.ransac_iterations;
  std::vector<int> sample(3);
  for (int it = 0; it < needed && it < params_.ransac_iterations; ++it) {
    sample[0] = pick(*rng);
    do sample[1] = pick(*rng); while (sample[1] == sample[0]);
    do sample[2] = pick(*rng); while (sample[2] == sample[0] || sample[2] == sample[1]);
    const auto hyp = SolvePose(camera_, obs, sample, T_guess, 10, 1e-6);
    if (!hyp.T_prev_cur.matrix().allFinite()) continue;
    score(hyp.T_prev_cur, &cur);
    if (cur.size() > best.size()) {
      best.swap(cur);
      T_best = hyp.T_prev_cur;
      // Adaptive bound: iterations for 99.9 % confidence of one all-inlier sample.
      const double w = double(best.size()) / n, w3 = w * w * w;
      if (w3 > 0.999999) needed = 0;
      else if (w3 > 1e-9) needed = static_cast<int>(std::ceil(std::log(1e-3) / std::log(1.0 - w3)));
    }
  }
  if (static_cast<int>(best.size()) < params_.min_inliers) return false;
  // Refine on the consensus, re-select the inliers with the refined motion, refine again.
  PoseSolverResult r = SolvePose(camera_, obs, best, T_best, 30, 1e-8);
  for (int round = 0; round < 2; ++round) {
    score(r.T_prev_cur, &cur);
    if (static_cast<int>(cur.size()) < params_.min_inliers) return false;
    best.swap(cur);
    r = SolvePose(camera_, obs, best, r.T_prev_cur, 30, 1e-8);
  }
  if (!r.T_prev_cur.matrix().allFinite()) return false;
  *inliers = best;
  *final_result = r;
  return r.converged;
}

const char* StereoOdometry::CheckInput(const cv::Mat& left, const cv::Mat& right) {
  if (left.empty() || right.empty()) return "empty image";
  if (left.type() != CV_8UC1 || right.type() != CV_8UC1) return "images must be 8-bit single channel";
  if (left.size() != right.size()) return "left and right image sizes differ";
  if (camera_.width == 0) {
    camera_.width = left.cols;
    camera_.height = left.rows;
  }
  if (left.cols != camera_.width || left.rows != camera_.height) return "image size differs from the camera model";
  const int min_side = 2 * params_.border_px + params_.klt_window;
  if (left.cols < min_side || left.rows < min_side) return "image too small";
  return nullptr;
}

void StereoOdometry::TrackPrevious(Candidates* c) const {
  if (!have_prev_ || prev_left_.empty()) return;
  const cv::Size win(params_.klt_window, params_.klt_window);
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, params_.klt_iterations, params_.klt_eps);
  // CheckInput made the camera's size that of the current images.
  const float w = static_cast<float>(camera_.width), h = static_cast<float>(camera_.height);
  auto inside = [&](const cv::Point2f& p) { return p.x >= 0 && p.y >= 0 && p.x < w && p.y < h; };
  std::vector<cv::Point2f> pred(prev_left_.size());
  std::vector<cv::Point2f> pred_right(prev_left_.size());
  for (size_t i = 0; i < prev_left_.size(); ++i) {
    const Eigen::Vector3d Xc = velocity_.linear().transpose() * (prev_X_[i] - velocity_.translation());
    if (Xc.z() > 0.1) {
      const Eigen::Vector4d z = ProjectStereo(camera_, Xc);
      pred[i] = cv::Point2f(float(z[0]), float(z[1]));
      pred_right[i] = cv::Point2f(float(z[2]), float(z[3]));
    } else {
      pred[i] = prev_left_[i];
      pred_right[i] = prev_left_[i];
    }
  }
  std::vector<uchar> st;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(prev_pyr_, cur_pyr_, prev_left_, pred, st, err, win, params_.klt_levels, term,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  std::vector<uchar> ok(st.begin(), st.end());
  if (params_.fb_threshold_px > 0) {
    std::vector<cv::Point2f> back = prev_left_;
    std::vector<uchar> st_back;
    // The backward track starts at the exact answer, so it needs no coarse level.
    cv::calcOpticalFlowPyrLK(cur_pyr_, prev_pyr_, pred, back, st_back, err, win, 1, term,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    const float thr2 = static_cast<float>(params_.fb_threshold_px * params_.fb_threshold_px);
    for (size_t i = 0; i < ok.size(); ++i) {
      const cv::Point2f dd = back[i] - prev_left_[i];
      if (!st_back[i] || dd.dot(dd) > thr2) ok[i] = 0;
    }
  }
  for (size_t i = 0; i < ok.size(); ++i) {
    if (!ok[i] || !inside(pred[i])) continue;
    // Shift the right-image prediction by the tracked left position (keeps the predicted disparity).
    const float disp = pred[i].x - pred_right[i].x;
    const cv::Point2f p = pred[i];
    c->left.push_back(p);
    c->guess_right.push_back(cv::Point2f(p.x - std::max(disp, 0.0f), p.y));
    c->track_of.push_back(static_cast<int>(i));
  }
}

StereoOdometry::StereoMatches StereoOdometry::MatchStereo(Candidates& c) const {
  // Tracked features start at their predicted disparity and need no coarse levels; new ones
  // start at zero disparity and need the pyramid.
  const cv::Size win(params_.klt_window, params_.klt_window);
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, params_.klt_iterations, params_.klt_eps);
  std::vector<uchar> st_r(c.left.size(), 0);
  std::vector<float> err_r;
  auto stereo_lk = [&](size_t begin, size_t end, int max_level) {
    if (begin >= end) return;
    std::vector<cv::Point2f> src(c.left.begin() + begin, c.left.begin() + end);
    std::vector<cv::Point2f> dst(c.guess_right.begin() + begin, c.guess_right.begin() + end);
    std::vector<uchar> st;
    cv::calcOpticalFlowPyrLK(cur_pyr_, right_pyr_, src, dst, st, err_r, win, max_level, term, cv::OPTFLOW_USE_INITIAL_FLOW);
    std::copy(dst.begin(), dst.end(), c.guess_right.begin() + begin);
    std::copy(st.begin(), st.end(), st_r.begin() + begin);
  };
  stereo_lk(0, c.tracked, params_.tracked_stereo_levels);
  stereo_lk(c.tracked, c.left.size(), params_.stereo_levels);
  StereoMatches s;
  s.left.reserve(c.left.size());
  for (size_t i = 0; i < c.left.size(); ++i) {
    if (!st_r[i]) continue;
    const cv::Point2f& l = c.left[i];
    const cv::Point2f& r = c.guess_right[i];
    const double disp = l.x - r.x;
    if (std::abs(r.y - l.y) > params_.stereo_row_tolerance_px) continue;
    if (disp > params_.max_disparity_px) continue;
    Eigen::Vector3d X;
    if (!Triangulate(camera_, l.x, 0.5 * (l.y + r.y), r.x, params_.min_disparity_px, &X)) continue;
    const int k = c.track_of[i];
    if (k >= 0) {
      StereoObservation o;
      o.X_prev = prev_X_[k];
      o.z = {l.x, l.y, r.x, r.y};
      o.weight = params_.reweighting ? 1.0 / (std::abs(l.x - camera_.cx) / std::abs(camera_.cx) + 0.05) : 1.0;
      if (params_.far_disparity_px > 0 && disp < params_.far_disparity_px)
        o.weight *= (disp * disp) / (params_.far_disparity_px * params_.far_disparity_px);
      s.obs.push_back(o);
      s.obs_next.push_back(static_cast<int>(s.left.size()));
      const cv::Point2f dl = l - prev_left_[k];
      s.flow.push_back(std::sqrt(dl.dot(dl)));
    }
    s.left.push_back(l);
    s.right.push_back(r);
    s.X.push_back(X);
    s.track.push_back(k);
  }
  return s;
}

const char* StereoOdometry::EstimateMotion(const StereoMatches& s, Motion* m, std::vector<uint8_t>* drop) {
  if (!have_prev_) return "first frame (no previous features)";
  if (static_cast<int>(s.obs.size()) < params_.min_inliers) return "too few circular matches";
  std::vector<int> inl;
  PoseSolverResult fin;
  if (!EstimateMotionRansac(camera_, s.obs, velocity_, params_, &rng_, &inl, &fin))
    return "motion estimation failed (too few inliers or no convergence)";
  m->T_prev_cur = fin.T_prev_cur;
  m->inliers = static_cast<int>(inl.size());
  m->reproj_rms_px = fin.rms_px;
  // Residual variance per unit weight, floored: frame-to-frame reprojection alone is optimistic.
  const int dof = std::max(1, 4 * fin.used - 6);
  const double s2 = std::max(fin.chi2 / dof, params_.pixel_sigma_floor_px * params_.pixel_sigma_floor_px);
  m->covariance = s2 * fin.information.inverse();
  std::vector<uint8_t> is_inlier(s.obs.size(), 0);
  for (int i : inl) is_inlier[i] = 1;
  for (size_t i = 0; i < s.obs.size(); ++i)
    if (!is_inlier[i]) (*drop)[s.obs_next[i]] = 1;  // a track inconsistent with the motion is not kept
  velocity_ = fin.T_prev_cur;
  const bool few = m->inliers < params_.degraded_inliers;
  m->status = (few || m->reproj_rms_px > params_.degraded_rms_px) ? Status::kDegraded : Status::kOk;
  if (m->status == Status::kDegraded) m->reason = few ? "few inliers" : "large reprojection error";
  return nullptr;
}

void StereoOdometry::FuseDisparities(const Eigen::Isometry3d& T, const std::vector<uint8_t>& drop, StereoMatches* s,
                                     std::vector<int>* count) const {
  // The previous point seen through the motion is an independent measurement of the current
  // disparity; averaging n frames divides its variance by n and removes most of the 1/d bias of
  // far points' triangulated depth.
  count->assign(s->left.size(), 1);
  const Eigen::Matrix3d Rt = T.linear().transpose();
  for (size_t j = 0; j < s->left.size(); ++j) {
    const int k = s->track[j];
    if (k < 0 || drop[j]) continue;
    const Eigen::Vector3d Xp = Rt * (prev_X_[k] - T.translation());
    if (Xp.z() < 0.1) continue;
    const Eigen::Vector4d zp = ProjectStereo(camera_, Xp);
    const int n = std::min(prev_count_[k], params_.fusion_frames - 1);
    const cv::Point2f& l = s->left[j];
    const cv::Point2f& r = s->right[j];
    const double d_meas = l.x - r.x, d_pred = zp[0] - zp[2];
    const double d = (n * d_pred + d_meas) / (n + 1);
    Eigen::Vector3d X;
    if (Triangulate(camera_, l.x, 0.5 * (l.y + r.y), l.x - d, params_.min_disparity_px, &X)) {
      s->X[j] = X;
      (*count)[j] = n + 1;
    }
  }
}

void StereoOdometry::KeepTracks(const StereoMatches& s, const std::vector<uint8_t>& drop, const std::vector<int>& count) {
  prev_left_.clear();
  prev_X_.clear();
  prev_count_.clear();
  for (size_t i = 0; i < s.left.size(); ++i) {
    if (drop[i]) continue;
    prev_left_.push_back(s.left[i]);
    prev_X_.push_back(s.X[i]);
    prev_count_.push_back(count[i]);
  }
}

Motion StereoOdometry::Process(const cv::Mat& left, const cv::Mat& right, int64_t utime) {
  // Profiling only (never used by the algorithm): thread CPU time, meaningful on a loaded core.
  ThreadCpuStopwatch total, phase;
  profile_ = StereoProfile{};
  Motion m;
  m.utime = utime;
  m.prev_utime = have_prev_ ? prev_utime_ : 0;
  m.T_prev_cur = velocity_;
  m.covariance = Matrix6d::Identity() * 1e6;  // no information unless estimated
  auto lost = [&](const char* why) {
    m.status = Status::kLost;
    m.reason = why;
    profile_.total_ms = total.ElapsedMs();
    return m;
  };
  if (const char* why = CheckInput(left, right)) return lost(why);

  // Pyramids: the left one keeps derivatives (it is the LK source now for stereo, next frame for
  // tracking); the right one is only a target.
  const cv::Size win(params_.klt_window, params_.klt_window);
  const int levels = std::max(params_.klt_levels, params_.stereo_levels);
  cv::buildOpticalFlowPyramid(left, cur_pyr_, win, levels, true);
  cv::buildOpticalFlowPyramid(right, right_pyr_, win, levels, false);
  profile_.pyramid_ms = phase.ElapsedMs();
  phase.Restart();

  Candidates c;
  TrackPrevious(&c);
  profile_.track_ms = phase.ElapsedMs();
  phase.Restart();

  // 2. New features in empty buckets.
  c.tracked = c.left.size();
  DetectBucketed(left, params_, &c.left, params_.detect_half_resolution && cur_pyr_.size() > 2 ? cur_pyr_[2] : cv::Mat());
  for (size_t i = c.tracked; i < c.left.size(); ++i) {
    c.guess_right.push_back(c.left[i]);
    c.track_of.push_back(-1);
  }
  profile_.detect_ms = phase.ElapsedMs();
  phase.Restart();
  if (c.left.empty()) {
    Reset();
    return lost("no features (textureless or black image)");
  }

  StereoMatches s = MatchStereo(c);
  profile_.stereo_ms = phase.ElapsedMs();
  phase.Restart();

  m.matches = static_cast<int>(s.obs.size());
  if (!s.flow.empty()) {
    std::vector<double> flow = s.flow;
    std::nth_element(flow.begin(), flow.begin() + flow.size() / 2, flow.end());
    m.parallax_px = flow[flow.size() / 2];
  }
  std::vector<uint8_t> drop(s.left.size(), 0);
  std::vector<int> count(s.left.size(), 1);
  if (const char* why = EstimateMotion(s, &m, &drop)) {
    m.status = Status::kLost;
    m.reason = why;
    if (have_prev_) velocity_ = Eigen::Isometry3d::Identity();  // a stale prediction would mislead the next match
  } else if (params_.fusion_frames > 1) {
    FuseDisparities(m.T_prev_cur, drop, &s, &count);
  }
  KeepTracks(s, drop, count);
  m.features = static_cast<int>(prev_left_.size());
  prev_pyr_.swap(cur_pyr_);
  prev_utime_ = utime;
  have_prev_ = !prev_left_.empty();
  profile_.estimate_ms = phase.ElapsedMs();
  profile_.total_ms = total.ElapsedMs();
  return m;
}

}  // namespace maploc::vo
