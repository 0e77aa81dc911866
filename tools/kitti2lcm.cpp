// `maploc kitti2lcm`: a KITTI odometry folder (+ optional per-frame GPS CSV) -> an LCM log with
// CAMERA_STEREO (raw GRAY8 pairs), GROUND_TRUTH (poses.txt) and GNSS (gnss_fix_t) per frame.
// Event timestamps are the frames' capture times, so the log replays at the dataset's rate.
#include <cstdio>
#include <map>

#include "camera_messages.hpp"
#include "maploc/camera/stereo_source.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/kitti.hpp"
#include "maploc/runtime/cli.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/progress.hpp"
#include "maploc/stereo_frame_t.hpp"
#include "tools.hpp"

namespace maploc::tools {

namespace {
struct Args {
  std::string kitti, gps, out;
  int64_t start_utime = camera::kKittiStartUtime;
  int max_frames = 0;
};

template <class T>
void WriteMsg(runtime::LogWriter& w, const std::string& channel, const T& m, std::vector<uint8_t>* buf) {
  buf->resize(static_cast<size_t>(m.getEncodedSize()));
  m.encode(buf->data(), 0, static_cast<int>(buf->size()));
  w.Write(m.utime, channel, buf->data(), buf->size());
}

void Convert(const Args& a) {
  const kitti::Sequence seq = kitti::OpenSequence(a.kitti);
  const camera::ImageSize size = camera::CheckSequenceImages(seq);
  std::map<int, kitti::GpsRow> gps;
  if (!a.gps.empty())
    for (const auto& row : kitti::ReadGpsCsv(a.gps)) gps[row.frame] = row;
  const size_t n = a.max_frames > 0 ? std::min<size_t>(seq.size(), static_cast<size_t>(a.max_frames)) : seq.size();
  runtime::LogWriter w(a.out);
  runtime::ProgressBar bar("kitti2lcm", static_cast<int64_t>(n));
  stereo_frame_t frame;
  ground_truth_t gt;
  gnss_fix_t fix;
  std::vector<uint8_t> pixels, buf;
  std::string why;
  int gps_written = 0;
  for (size_t i = 0; i < n; ++i) {
    const int64_t utime = a.start_utime + static_cast<int64_t>(seq.times_s[i] * 1e6 + 0.5);
    if (!camera::LoadGray(seq.left_images[i], size, &pixels, &why)) throw Error(why);
    camera::FillGrayImage(utime, size, pixels, &frame.left);
    if (!camera::LoadGray(seq.right_images[i], size, &pixels, &why)) throw Error(why);
    camera::FillGrayImage(utime, size, pixels, &frame.right);
    frame.utime = utime;
    frame.seq = static_cast<int32_t>(i);
    frame.frame_index = static_cast<int32_t>(i);
    // Ground truth and GNSS of a frame come just before it (the camera module forwards what
    // precedes each frame along with it).
    if (!seq.poses.empty()) {
      camera::FillGroundTruth(utime, static_cast<int>(i), seq.poses[i], &gt);
      gt.seq = static_cast<int32_t>(i);
      WriteMsg(w, "GROUND_TRUTH", gt, &buf);
    }
    auto it = gps.find(static_cast<int>(i));
    if (it != gps.end()) {
      camera::FillGnssFix(utime, it->second, &fix);
      fix.seq = gps_written++;
      WriteMsg(w, "GNSS", fix, &buf);
    }
    WriteMsg(w, "CAMERA_STEREO", frame, &buf);
    bar.Update(static_cast<int64_t>(i + 1));
  }
  bar.Finish();
  w.Flush();
  std::printf("kitti2lcm: %s -> %s: %zu stereo frames %dx%d, %zu ground-truth poses, %d GNSS fixes, %lld events\n",
              a.kitti.c_str(), a.out.c_str(), n, size.width, size.height, seq.poses.empty() ? size_t{0} : n,
              gps_written, static_cast<long long>(w.events()));
}
}  // namespace

void RegisterKitti2Lcm(cli::Cli& cli) {
  auto a = std::make_shared<Args>();
  CLI::App* c = cli.root->add_subcommand(
      "kitti2lcm",
      "Convert a KITTI odometry folder (image_0/1, calib.txt, times.txt[, poses.txt]) to an LCM log: "
      "CAMERA_STEREO, GROUND_TRUTH and, with --gps, GNSS.\n"
      "Example: maploc kitti2lcm --kitti data/kitti_06 --gps data/kitti_06/gps.csv --out out/kitti_06.lcm");
  c->add_option("--kitti", a->kitti, "KITTI odometry sequence folder")->required();
  c->add_option("--gps", a->gps, "per-frame GPS CSV (frame,raw_frame,lat_deg,lon_deg,alt_m)");
  c->add_option("--out", a->out, "output LCM log")->required();
  c->add_option("--start-utime", a->start_utime, "capture time of frame 0 [us since epoch]");
  c->add_option("--max-frames", a->max_frames, "convert only the first N frames (0 = all)");
  c->callback([a] { Convert(*a); });
}

}  // namespace maploc::tools
