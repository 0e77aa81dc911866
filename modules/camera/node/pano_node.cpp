// The panoramic source: replays an N-camera rig (a rig folder or a log of CAMERA_PANO frames) at a
// fixed rate, every camera's image of a frame in one pano_frame_t, masks applied (masked pixels
// published as 0, see maploc/camera/rig.hpp), plus GROUND_TRUTH and GNSS of the frame when the
// rig has them. Like the stereo camera it is a sensor driver (IsSource): `--replay` replaces it
// by the log. Its Step reads the frame's images from disk: that I/O is the driver's job.
#include <memory>

#include "camera_messages.hpp"
#include "camera_node.hpp"
#include "maploc/camera/rig.hpp"
#include "maploc/common/error.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/gnss_fix_t.hpp"
#include "maploc/pano_frame_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/message_header.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/runtime/types.hpp"

namespace maploc::camera {

using namespace maploc::runtime;

namespace {

class PanoCameraModule : public Module {
 public:
  void Configure(const ConfigNode& cfg) override {
    ReadParams(cfg, &p_);
    std::string why;
    if (!p_.Validate(&why)) throw Error(cfg.Where(why.substr(0, why.find(':'))) + why.substr(why.find(':')));
    int64_t source_frames = 0;
    if (!p_.rig_dir.empty()) {
      rig_ = OpenRig(p_.rig_dir);  // throws naming rig.txt / times.txt / the image
      masks_ = LoadRigMasks(rig_);
      source_frames = static_cast<int64_t>(rig_.size());
      gps_row_.assign(rig_.size(), -1);
      for (size_t k = 0; k < rig_.gps.size(); ++k) gps_row_[static_cast<size_t>(rig_.gps[k].frame)] = static_cast<int>(k);
      pixels_.resize(rig_.cameras.size());
      for (size_t c = 0; c < rig_.cameras.size(); ++c)
        pixels_[c].reserve(static_cast<size_t>(rig_.cameras[c].size.width) * rig_.cameras[c].size.height);
    } else {
      source_frames = ScanLog();
    }
    frames_ = (source_frames + p_.frame_step - 1) / p_.frame_step;
    if (p_.max_frames > 0 && p_.max_frames < frames_) frames_ = p_.max_frames;
  }

  void Connect(Ports& ports) override {
    out_ = ports.AddOutput<pano_frame_t>(p_.channel);
    const bool from_log = !p_.log.empty();
    if (!p_.ground_truth_channel.empty() && (from_log || !rig_.poses.empty()))
      gt_out_ = ports.AddOutput<ground_truth_t>(p_.ground_truth_channel);
    if (!p_.gnss_channel.empty() && (from_log || !rig_.gps.empty()))
      gnss_out_ = ports.AddOutput<gnss_fix_t>(p_.gnss_channel);
    read_errors_ = ports.AddCounter("read_errors");
    log_ = &ports.log();
    ports.SetPeriodic(2.0);
    pano_frame_t& m = out_->msg();
    if (!from_log) {
      m.num_cameras = static_cast<int8_t>(rig_.cameras.size());
      m.cameras.resize(rig_.cameras.size());
    }
  }

  StepStatus Step(const StepContext& ctx) noexcept override {
    if (next_ >= frames_) {
      if (!p_.loop) return StepStatus::kEndOfData;
      next_ = 0;
      if (reader_) reader_->Rewind();
      log_frame_ = 0;
    }
    const bool ok = reader_ ? StepLog(ctx) : StepRig(ctx);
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

  bool StepRig(const StepContext& ctx) {
    const size_t i = static_cast<size_t>(next_ * p_.frame_step);
    // The stereo camera stamps KITTI frames the same way, so both sources of one drive agree.
    const int64_t utime = Stamp(ctx, kKittiStartUtime + static_cast<int64_t>(rig_.times_s[i] * 1e6));
    pano_frame_t& m = out_->msg();
    for (size_t c = 0; c < rig_.cameras.size(); ++c) {
      if (!LoadGray(rig_.images[c][i], rig_.cameras[c].size, &pixels_[c], &why_)) return Fail(ctx);
      ApplyMask(masks_[c], &pixels_[c]);
      FillGrayImage(utime, rig_.cameras[c].size, pixels_[c], &m.cameras[c]);
    }
    m.utime = utime;
    m.frame_index = static_cast<int32_t>(i);
    out_->Publish();
    if (gt_out_ != nullptr) {
      FillGroundTruth(utime, static_cast<int>(i), rig_.poses[i], &gt_out_->msg());
      gt_out_->Publish();
    }
    if (gnss_out_ != nullptr && gps_row_[i] >= 0) {
      FillGnssFix(utime, rig_.gps[static_cast<size_t>(gps_row_[i])], &gnss_out_->msg());
      gnss_out_->Publish();
    }
    return true;
  }

  // Forwards the ground truth and GNSS that precede the next published frame, then the frame.
  bool StepLog(const StepContext& ctx) {
    bool pending_gt = false, pending_gnss = false;
    while (reader_->Next(&ev_)) {
      const int size = static_cast<int>(ev_.data.size());
      if (gt_out_ != nullptr && ev_.channel == p_.ground_truth_channel) {
        pending_gt = gt_out_->msg().decode(ev_.data.data(), 0, size) >= 0;
        continue;
      }
      if (gnss_out_ != nullptr && ev_.channel == p_.gnss_channel) {
        pending_gnss = gnss_out_->msg().decode(ev_.data.data(), 0, size) >= 0;
        continue;
      }
      if (ev_.channel != p_.channel) continue;
      if (log_frame_++ % p_.frame_step != 0) {  // a skipped frame takes its GT / GNSS with it
        pending_gt = pending_gnss = false;
        continue;
      }
      pano_frame_t& m = out_->msg();
      if (m.decode(ev_.data.data(), 0, size) < 0) {
        why_ = "undecodable frame";
        return Fail(ctx);
      }
      const int64_t source_utime = m.utime;
      const int64_t utime = Stamp(ctx, source_utime);
      m.utime = utime;
      for (auto& im : m.cameras) im.utime = utime;
      out_->Publish();
      if (pending_gt && gt_out_->msg().utime == source_utime) {
        gt_out_->msg().utime = utime;
        gt_out_->Publish();
      }
      if (pending_gnss && gnss_out_->msg().utime == source_utime) {
        gnss_out_->msg().utime = utime;
        gnss_out_->Publish();
      }
      return true;
    }
    why_ = "log ended early";
    return Fail(ctx);
  }

  bool Fail(const StepContext& ctx) {
    log_->Warn(ctx.now_us, "panoramic frame %g could not be read", static_cast<double>(next_));
    return false;
  }

  /// Checks the whole log up front: type of every `channel` event, camera count and image sizes.
  int64_t ScanLog() {
    reader_ = std::make_unique<LogReader>(p_.log);
    pano_frame_t m;
    std::vector<ImageSize> first;
    int64_t n = 0;
    while (reader_->Next(&ev_)) {
      if (ev_.channel != p_.channel) continue;
      const std::string where = "log " + p_.log + " event " + std::to_string(ev_.eventnum);
      MessageHeader h;
      if (!ParseMessageHeader(ev_.data.data(), ev_.data.size(), &h) || h.fingerprint != pano_frame_t::getHash())
        throw Error(where + ": channel " + p_.channel + " carries " + DescribeFingerprint(h.fingerprint) +
                    " where maploc.pano_frame_t was expected (wrong fingerprint)");
      if (m.decode(ev_.data.data(), 0, static_cast<int>(ev_.data.size())) < 0)
        throw Error(where + ": undecodable pano_frame_t");
      if (m.num_cameras < 1) throw Error(where + ": a panoramic frame without cameras");
      std::vector<ImageSize> sizes;
      for (const auto& im : m.cameras) sizes.push_back(ImageSize{im.width, im.height});
      if (n == 0) first = sizes;
      if (sizes != first)
        throw Error(where + ": " + std::to_string(sizes.size()) + " cameras / image sizes differ from the first frame's (" +
                    std::to_string(first.size()) + " cameras, camera 0 " + std::to_string(first[0].width) + "x" +
                    std::to_string(first[0].height) + ")");
      ++n;
    }
    if (!reader_->first_problem().empty()) throw Error(reader_->first_problem());
    if (n == 0) throw Error("log " + p_.log + ": no " + p_.channel + " events");
    reader_->Rewind();
    return n;
  }

  PanoCameraParams p_;
  Rig rig_;
  std::vector<std::vector<uint8_t>> masks_, pixels_;
  std::vector<int> gps_row_;  // frame -> row of rig_.gps, -1 = no fix
  std::unique_ptr<LogReader> reader_;
  LogEvent ev_;
  int64_t frames_ = 0, next_ = 0, log_frame_ = 0;
  std::string why_;
  Output<pano_frame_t>* out_ = nullptr;
  Output<ground_truth_t>* gt_out_ = nullptr;
  Output<gnss_fix_t>* gnss_out_ = nullptr;
  int64_t* read_errors_ = nullptr;
  RtLog* log_ = nullptr;
};

}  // namespace

bool PanoCameraParams::Validate(std::string* why) const {
  if (rig_dir.empty() == log.empty()) {
    *why = "rig: set exactly one of 'rig' (a rig folder) or 'log' (an LCM log)";
    return false;
  }
  if (stamp != "clock" && stamp != "source") {
    *why = "stamp: expected 'clock' (capture time = publish time) or 'source' (the rig's / log's times)";
    return false;
  }
  if (channel.empty()) {
    *why = "channel: must not be empty";
    return false;
  }
  return true;
}

void RegisterPanoCameraModule() {
  RegisterModule("pano_camera",
                 "panoramic frames from an N-camera rig folder or a log at a fixed rate (CAMERA_PANO, GROUND_TRUTH, GNSS)",
                 [] { return std::make_unique<PanoCameraModule>(); });
}

}  // namespace maploc::camera
