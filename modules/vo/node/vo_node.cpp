#include "vo_node.hpp"

#include <opencv2/imgcodecs.hpp>

#include "camera_file.hpp"
#include "maploc/common/error.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/runtime/registry.hpp"

namespace maploc::vo {

void VoNode::Configure(const runtime::ConfigNode& cfg) {
  runtime::ReadParams(cfg, &p_);
  std::string err;
  if (!p_.stereo.Validate(&err)) throw Error(cfg.Where("stereo") + ": " + err);
  if (p_.calib.empty() == p_.camera_yaml.empty())
    throw Error(cfg.Where("calib") + ": set exactly one of 'calib' (KITTI calib.txt) or 'camera_yaml'");
  const CameraModel cam = p_.calib.empty() ? CameraModelFromYaml(p_.camera_yaml) : CameraModelFromKitti(p_.calib);
  vo_ = std::make_unique<StereoOdometry>(cam, p_.stereo);
}

void VoNode::Connect(runtime::Ports& ports) {
  // Latest: when VO falls behind it skips to the newest pair (motion is then over two frames).
  frames_ = ports.AddInput<stereo_frame_t>(p_.input, runtime::InputPolicy::Latest());
  out_ = ports.AddOutput<vo_delta_t>(p_.output);
  lost_ = ports.AddCounter("lost");
  degraded_ = ports.AddCounter("degraded");
  bad_image_ = ports.AddCounter("bad_image");
  log_ = &ports.log();
}

namespace {
// A view of a raw GRAY8 image (no copy), or a decoded PNG; empty when neither.
cv::Mat ImageView(const image_t& img) {
  if (img.pixel_format == image_t::FORMAT_GRAY8) {
    if (img.width <= 0 || img.height <= 0 || img.stride < img.width ||
        static_cast<int64_t>(img.size) < static_cast<int64_t>(img.stride) * img.height)
      return {};
    return cv::Mat(img.height, img.width, CV_8UC1, const_cast<uint8_t*>(img.data.data()), static_cast<size_t>(img.stride));
  }
  if (img.pixel_format == image_t::FORMAT_PNG && img.size > 0) {
    try {
      return cv::imdecode(cv::Mat(1, img.size, CV_8UC1, const_cast<uint8_t*>(img.data.data())), cv::IMREAD_GRAYSCALE);
    } catch (...) {
      return {};
    }
  }
  return {};
}
}  // namespace

runtime::StepStatus VoNode::Step(const runtime::StepContext& ctx) noexcept {
  if (!frames_->Take()) return runtime::StepStatus::kIdle;
  const stereo_frame_t& f = frames_->msg();
  const cv::Mat left = ImageView(f.left), right = ImageView(f.right);
  if (left.empty() || right.empty()) ++*bad_image_;
  Motion m;
  try {
    m = vo_->Process(left, right, f.utime);  // never throws by contract; OpenCV could on OOM
  } catch (...) {
    m.status = Status::kLost;
    m.reason = "exception in VO";
    m.utime = f.utime;
  }
  vo_delta_t& d = out_->msg();
  d.utime = f.utime;
  d.prev_utime = m.prev_utime != 0 ? m.prev_utime : last_utime_;
  last_utime_ = f.utime;
  d.status = static_cast<int8_t>(m.status);
  d.kind = vo_delta_t::KIND_STEREO;
  d.simulated = false;
  const Eigen::Quaterniond q(m.T_prev_cur.linear());
  for (int i = 0; i < 3; ++i) d.t_prev_cur[i] = m.T_prev_cur.translation()[i];
  d.q_prev_cur[0] = q.w();
  d.q_prev_cur[1] = q.x();
  d.q_prev_cur[2] = q.y();
  d.q_prev_cur[3] = q.z();
  for (int i = 0; i < 36; ++i) d.cov_6dof[i] = m.covariance(i / 6, i % 6);
  const PlanarDelta pd = ToPlanar(m.T_prev_cur, m.covariance);
  d.dx = pd.delta.x;
  d.dy = pd.delta.y;
  d.dheading = pd.delta.theta;
  for (int i = 0; i < 9; ++i) d.cov_planar[i] = pd.covariance(i / 3, i % 3);
  // Lost frames carry no measurement: the integrated pose stays where it was.
  if (m.status != Status::kLost) odom_.Add(pd);
  d.odom_x = odom_.pose().x;
  d.odom_y = odom_.pose().y;
  d.odom_heading = odom_.pose().theta;
  d.odom_distance = odom_.distance_m();
  d.inliers = m.inliers;
  d.reproj_error_px = static_cast<float>(m.reproj_rms_px);
  d.parallax_px = static_cast<float>(m.parallax_px);
  d.ground_scale = -1.0f;
  out_->Publish();
  switch (m.status) {
    case Status::kOk: return runtime::StepStatus::kOk;
    case Status::kDegraded:
      ++*degraded_;
      return runtime::StepStatus::kDegraded;
    case Status::kLost:
      ++*lost_;
      if (m.prev_utime != 0) log_->Warn(ctx.now_us, "vo lost (inliers %g)", static_cast<double>(m.inliers));
      return runtime::StepStatus::kError;
  }
  return runtime::StepStatus::kOk;
}

void RegisterVoNode() {
  runtime::RegisterModule("vo", "stereo visual odometry: CAMERA_STEREO -> VO_DELTA",
                          [] { return std::make_unique<VoNode>(); });
}

}  // namespace maploc::vo
