// `maploc rig2lcm`: an N-camera rig folder (maploc/camera/rig.hpp) -> an LCM log with CAMERA_PANO
// (every camera's image of a frame, masks applied, raw GRAY8 or PNG), GROUND_TRUTH (poses.txt) and
// GNSS (gps.csv) per frame. Event timestamps are the capture times (the same stamping as
// kitti2lcm), so a rig log and a stereo log of one drive replay side by side.
#include <cstdio>

#include <opencv2/imgcodecs.hpp>

#include "camera_messages.hpp"
#include "maploc/camera/rig.hpp"
#include "maploc/common/error.hpp"
#include "maploc/pano_frame_t.hpp"
#include "maploc/runtime/cli.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/progress.hpp"
#include "tools.hpp"

namespace maploc::tools {

namespace {
struct Args {
  std::string rig, out, channel = "CAMERA_PANO";
  int64_t start_utime = camera::kKittiStartUtime;
  int every = 1, max_frames = 0;
  bool png = false;
};

template <class T>
void WriteMsg(runtime::LogWriter& w, const std::string& channel, const T& m, std::vector<uint8_t>* buf) {
  buf->resize(static_cast<size_t>(m.getEncodedSize()));
  m.encode(buf->data(), 0, static_cast<int>(buf->size()));
  w.Write(m.utime, channel, buf->data(), buf->size());
}

void ToPng(const camera::ImageSize& size, std::vector<uint8_t>* pixels, image_t* img) {
  const cv::Mat view(size.height, size.width, CV_8UC1, pixels->data());
  img->data.clear();
  if (!cv::imencode(".png", view, img->data)) throw Error("rig2lcm: PNG encoding failed");
  img->pixel_format = image_t::FORMAT_PNG;
  img->size = static_cast<int32_t>(img->data.size());
}

void Convert(const Args& a) {
  if (a.every < 1) throw Error("--every must be >= 1, got " + std::to_string(a.every));
  const camera::Rig rig = camera::OpenRig(a.rig);
  const auto masks = camera::LoadRigMasks(rig);
  std::vector<int> gps_row(rig.size(), -1);
  for (size_t k = 0; k < rig.gps.size(); ++k) gps_row[static_cast<size_t>(rig.gps[k].frame)] = static_cast<int>(k);
  std::vector<size_t> frames;
  for (size_t i = 0; i < rig.size(); i += static_cast<size_t>(a.every))
    if (a.max_frames <= 0 || frames.size() < static_cast<size_t>(a.max_frames)) frames.push_back(i);
  runtime::LogWriter w(a.out);
  runtime::ProgressBar bar("rig2lcm", static_cast<int64_t>(frames.size()));
  pano_frame_t frame;
  frame.num_cameras = static_cast<int8_t>(rig.cameras.size());
  frame.cameras.resize(rig.cameras.size());
  ground_truth_t gt;
  gnss_fix_t fix;
  std::vector<uint8_t> pixels, buf;
  std::string why;
  int written = 0, gps_written = 0;
  for (size_t i : frames) {
    const int64_t utime = a.start_utime + static_cast<int64_t>(rig.times_s[i] * 1e6 + 0.5);
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      if (!camera::LoadGray(rig.images[c][i], rig.cameras[c].size, &pixels, &why)) throw Error(why);
      camera::ApplyMask(masks[c], &pixels);
      camera::FillGrayImage(utime, rig.cameras[c].size, pixels, &frame.cameras[c]);
      if (a.png) ToPng(rig.cameras[c].size, &pixels, &frame.cameras[c]);
    }
    frame.utime = utime;
    frame.seq = written;
    frame.frame_index = static_cast<int32_t>(i);
    // Ground truth and GNSS of a frame come just before it (the pano_camera module forwards what
    // precedes each frame along with it).
    if (!rig.poses.empty()) {
      camera::FillGroundTruth(utime, static_cast<int>(i), rig.poses[i], &gt);
      gt.seq = written;
      WriteMsg(w, "GROUND_TRUTH", gt, &buf);
    }
    if (gps_row[i] >= 0) {
      camera::FillGnssFix(utime, rig.gps[static_cast<size_t>(gps_row[i])], &fix);
      fix.seq = gps_written++;
      WriteMsg(w, "GNSS", fix, &buf);
    }
    WriteMsg(w, a.channel, frame, &buf);
    bar.Update(++written);
  }
  bar.Finish();
  w.Flush();
  std::printf("rig2lcm: %s -> %s: %d panoramic frames x %zu cameras (%dx%d, %s), %d ground-truth poses, %d GNSS "
              "fixes, %lld events\n",
              a.rig.c_str(), a.out.c_str(), written, rig.cameras.size(), rig.cameras[0].size.width,
              rig.cameras[0].size.height, a.png ? "PNG" : "raw GRAY8", rig.poses.empty() ? 0 : written, gps_written,
              static_cast<long long>(w.events()));
}
}  // namespace

void RegisterRig2Lcm(cli::Cli& cli) {
  auto a = std::make_shared<Args>();
  CLI::App* c = cli.root->add_subcommand(
      "rig2lcm",
      "Convert an N-camera rig folder (rig.txt, cam*/, times.txt[, poses.txt, gps.csv, masks/]) to an LCM log: "
      "CAMERA_PANO, GROUND_TRUTH and GNSS.\n"
      "Example: maploc rig2lcm --rig data/rig_06 --out out/rig_06.lcm");
  c->add_option("--rig", a->rig, "rig folder")->required();
  c->add_option("--out", a->out, "output LCM log")->required();
  c->add_option("--channel", a->channel, "panoramic frame channel")->capture_default_str();
  c->add_option("--start-utime", a->start_utime, "capture time of frame 0 [us since epoch]");
  c->add_option("--every", a->every, "keep every n-th frame (10 Hz frames, --every 5: a 2 Hz head)")->capture_default_str();
  c->add_option("--max-frames", a->max_frames, "write at most N frames (0 = all)");
  c->add_flag("--png", a->png, "store the images PNG-compressed (smaller logs; placerec decodes them, off the live path)");
  c->callback([a] { Convert(*a); });
}

}  // namespace maploc::tools
