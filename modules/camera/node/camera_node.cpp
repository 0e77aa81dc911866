// The camera module: replays stereo frames from a KITTI odometry folder or from an LCM log at a
// fixed rate and publishes CAMERA_STEREO (+ GROUND_TRUTH when the source has it). It is the
// sensor driver of the pipeline (IsSource): in `maploc run --replay` the log takes its place.
// Its Step reads one frame from disk: that I/O is the job of a driver, and what STATS_CAMERA
// step times measure.
#include "camera_node.hpp"

#include <memory>

#include "camera_messages.hpp"
#include "maploc/common/error.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/message_header.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/runtime/types.hpp"
#include "maploc/stereo_frame_t.hpp"

namespace maploc::camera {

using namespace maploc::runtime;

namespace {

class CameraModule : public Module {
 public:
  void Configure(const ConfigNode& cfg) override {
    ReadParams(cfg, &p_);
    std::string why;
    if (!p_.Validate(&why)) throw Error(cfg.Where(why.substr(0, why.find(':'))) + why.substr(why.find(':')));
    if (!p_.kitti_dir.empty()) {
      seq_ = kitti::OpenSequence(p_.kitti_dir);  // throws naming calib.txt / times.txt / images
      size_ = CheckSequenceImages(seq_);
      frames_ = static_cast<int64_t>(seq_.size());
    } else {
      ScanLog();
    }
    if (p_.max_frames > 0 && p_.max_frames < frames_) frames_ = p_.max_frames;
  }

  void Connect(Ports& ports) override {
    out_ = ports.AddOutput<stereo_frame_t>(p_.channel);
    const bool has_gt = !p_.ground_truth_channel.empty() && (p_.kitti_dir.empty() || !seq_.poses.empty());
    if (has_gt) gt_out_ = ports.AddOutput<ground_truth_t>(p_.ground_truth_channel);
    read_errors_ = ports.AddCounter("read_errors");
    log_ = &ports.log();
    ports.SetPeriodic(10.0);
  }

  StepStatus Step(const StepContext& ctx) noexcept override {
    if (next_ >= frames_) {
      if (!p_.loop) return StepStatus::kEndOfData;
      next_ = 0;
      if (reader_) reader_->Rewind();
    }
    const bool ok = reader_ ? StepLog(ctx) : StepKitti(ctx);
    ++next_;
    if (!ok) {
      ++*read_errors_;
      return StepStatus::kError;
    }
    return StepStatus::kOk;
  }

  bool IsSource() const override { return true; }

 private:
  int64_t Stamp(const StepContext& ctx, int64_t source_utime) const {
    return p_.stamp == "clock" ? ctx.now_us : source_utime;
  }

  bool StepKitti(const StepContext& ctx) {
    const size_t i = static_cast<size_t>(next_);
    const int64_t utime = Stamp(ctx, kKittiStartUtime + static_cast<int64_t>(seq_.times_s[i] * 1e6));
    stereo_frame_t& m = out_->msg();
    if (!LoadGray(seq_.left_images[i], size_, &pixels_, &why_)) return Fail(ctx);
    FillGrayImage(utime, size_, pixels_, &m.left);
    if (!LoadGray(seq_.right_images[i], size_, &pixels_, &why_)) return Fail(ctx);
    FillGrayImage(utime, size_, pixels_, &m.right);
    m.utime = utime;
    m.frame_index = static_cast<int32_t>(i);
    out_->Publish();
    if (gt_out_ != nullptr) {
      FillGroundTruth(utime, static_cast<int>(i), seq_.poses[i], &gt_out_->msg());
      gt_out_->Publish();
    }
    return true;
  }

  bool StepLog(const StepContext& ctx) {
    // Forward the ground truth that precedes the next frame, then the frame itself.
    while (reader_->Next(&ev_)) {
      if (gt_out_ != nullptr && ev_.channel == p_.ground_truth_channel) {
        if (gt_out_->msg().decode(ev_.data.data(), 0, static_cast<int>(ev_.data.size())) >= 0) pending_gt_ = true;
        continue;
      }
      if (ev_.channel != p_.channel) continue;
      stereo_frame_t& m = out_->msg();
      if (m.decode(ev_.data.data(), 0, static_cast<int>(ev_.data.size())) < 0) {
        why_ = "undecodable frame";
        return Fail(ctx);
      }
      const int64_t utime = Stamp(ctx, m.utime);
      m.utime = m.left.utime = m.right.utime = utime;
      out_->Publish();
      if (pending_gt_ && gt_out_->msg().frame_index == m.frame_index) {
        gt_out_->msg().utime = utime;
        gt_out_->Publish();
      }
      pending_gt_ = false;
      return true;
    }
    why_ = "log ended early";
    return Fail(ctx);
  }

  bool Fail(const StepContext& ctx) {
    log_->Warn(ctx.now_us, "frame %g could not be read", static_cast<double>(next_));
    return false;
  }

  /// Checks the whole log up front: frame count, type of every CAMERA_STEREO event, image sizes.
  void ScanLog() {
    reader_ = std::make_unique<LogReader>(p_.log);
    stereo_frame_t m;
    ImageSize first;
    while (reader_->Next(&ev_)) {
      if (ev_.channel != p_.channel) continue;
      MessageHeader h;
      if (!ParseMessageHeader(ev_.data.data(), ev_.data.size(), &h) || h.fingerprint != stereo_frame_t::getHash())
        throw Error("log " + p_.log + " event " + std::to_string(ev_.eventnum) + ": channel " + p_.channel +
                    " carries " + DescribeFingerprint(h.fingerprint) +
                    " where maploc.stereo_frame_t was expected (wrong fingerprint)");
      if (m.decode(ev_.data.data(), 0, static_cast<int>(ev_.data.size())) < 0)
        throw Error("log " + p_.log + " event " + std::to_string(ev_.eventnum) + ": undecodable stereo_frame_t");
      const ImageSize s{m.left.width, m.left.height};
      if (frames_ == 0) first = s;
      if (!(s == first) || !(ImageSize{m.right.width, m.right.height} == first) ||
          m.left.size != m.left.stride * m.left.height)
        throw Error("log " + p_.log + " event " + std::to_string(ev_.eventnum) + ": image is " +
                    std::to_string(s.width) + "x" + std::to_string(s.height) + ", expected " +
                    std::to_string(first.width) + "x" + std::to_string(first.height) + " (the first frame's size)");
      ++frames_;
    }
    if (!reader_->first_problem().empty()) throw Error(reader_->first_problem());
    if (frames_ == 0) throw Error("log " + p_.log + ": no " + p_.channel + " events");
    reader_->Rewind();
  }

  CameraParams p_;
  kitti::Sequence seq_;
  ImageSize size_;
  std::unique_ptr<LogReader> reader_;
  LogEvent ev_;
  int64_t frames_ = 0, next_ = 0;
  bool pending_gt_ = false;
  std::vector<uint8_t> pixels_;
  std::string why_;
  Output<stereo_frame_t>* out_ = nullptr;
  Output<ground_truth_t>* gt_out_ = nullptr;
  int64_t* read_errors_ = nullptr;
  RtLog* log_ = nullptr;
};

}  // namespace

bool CameraParams::Validate(std::string* why) const {
  if (kitti_dir.empty() == log.empty()) {
    *why = "kitti: set exactly one of 'kitti' (a KITTI odometry folder) or 'log' (an LCM log)";
    return false;
  }
  if (stamp != "clock" && stamp != "source") {
    *why = "stamp: expected 'clock' (capture time = publish time) or 'source' (the dataset's times)";
    return false;
  }
  if (channel.empty()) {
    *why = "channel: must not be empty";
    return false;
  }
  if (max_frames < 0) {
    *why = "max_frames: must be >= 0 (0 = all)";
    return false;
  }
  return true;
}

void RegisterCameraModule() {
  RegisterModule("camera", "stereo frames from a KITTI folder or a log at a fixed rate (CAMERA_STEREO, GROUND_TRUTH)",
                 [] { return std::make_unique<CameraModule>(); });
}

}  // namespace maploc::camera
