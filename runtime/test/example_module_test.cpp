// The minimal module of runtime/README.md, compiled and run so the documentation cannot rot.
#include <catch2/catch.hpp>

#include "maploc/common/error.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/runtime/runtime.hpp"
#include "maploc/stereo_frame_t.hpp"
#include "maploc/vo_delta_t.hpp"
#include "maploc/common/build_paths.hpp"

// ---- README example begins ----
namespace example {
using namespace maploc::runtime;

struct StillParams {
  double rate_hz = 10.0;               // output rate [Hz]
  std::string input = "CAMERA_STEREO";  // stereo frames to follow
  std::string output = "VO_DELTA";
};

/// Publishes "no motion" for the newest stereo frame at a fixed rate.
class StillVoModule : public Module {
 public:
  void Configure(const ConfigNode& cfg) override {
    p_.rate_hz = cfg.Get("rate_hz", p_.rate_hz);  // reading rate_hz here makes it the module's key
    p_.input = cfg.Get("input", p_.input);
    p_.output = cfg.Get("output", p_.output);
    if (!(p_.rate_hz > 0)) throw maploc::Error(cfg.Where("rate_hz") + ": must be > 0 [Hz]");
  }
  void Connect(Ports& ports) override {
    frames_ = ports.AddInput<maploc::stereo_frame_t>(p_.input, InputPolicy::Latest());
    out_ = ports.AddOutput<maploc::vo_delta_t>(p_.output);
    stale_ = ports.AddCounter("stale_frames");
    log_ = &ports.log();
    ports.SetPeriodic(p_.rate_hz);
  }
  StepStatus Step(const StepContext& ctx) noexcept override {
    if (!frames_->Take()) {  // nothing new since the last step
      ++*stale_;
      return StepStatus::kIdle;
    }
    maploc::vo_delta_t& m = out_->msg();
    m.prev_utime = m.utime;
    m.utime = frames_->msg().utime;  // keep the capture time: latency = now - utime downstream
    m.status = maploc::vo_delta_t::STATUS_OK;
    m.q_prev_cur[0] = 1.0;
    out_->Publish();  // stamps seq, encodes into a preallocated buffer
    if (ctx.missed_periods > 0) log_->Warn(ctx.now_us, "missed %g periods", double(ctx.missed_periods));
    return StepStatus::kOk;
  }

 private:
  StillParams p_;
  Input<maploc::stereo_frame_t>* frames_ = nullptr;
  Output<maploc::vo_delta_t>* out_ = nullptr;
  int64_t* stale_ = nullptr;
  RtLog* log_ = nullptr;
};

/// Called from the module's Register<Name>Cli(cli::Cli&), which main() calls at start-up.
inline void RegisterStillVo() {
  RegisterModule("still_vo", "zero-motion VO for tests", [] { return std::make_unique<StillVoModule>(); });
}
}  // namespace example
// ---- README example ends ----

TEST_CASE("readme example module runs in lockstep on a replayed log", "[example]") {
  using namespace maploc::runtime;
  example::RegisterStillVo();
  const std::string log = std::string(MAPLOC_BINARY_DIR) + "/tests/example_in.lcm";
  {
    LogWriter w(log);
    maploc::stereo_frame_t f{};
    f.left.pixel_format = f.right.pixel_format = maploc::image_t::FORMAT_GRAY8;
    for (int i = 0; i < 20; ++i) {  // 20 frames at 5 Hz = 4 s
      f.utime = 1000000 + i * 200000;
      f.seq = i;
      f.frame_index = i;
      std::vector<uint8_t> b(static_cast<size_t>(f.getEncodedSize()));
      f.encode(b.data(), 0, static_cast<int>(b.size()));
      w.Write(f.utime, "CAMERA_STEREO", b.data(), b.size());
    }
  }
  Runtime rt(ConfigNode::FromString("modules:\n  vo: {type: still_vo, rate_hz: 10}\n", "example.yaml"), true);
  RunOptions opt;
  opt.mode = RunOptions::Mode::kLockstep;
  opt.replay_log = log;
  opt.record_path = std::string(MAPLOC_BINARY_DIR) + "/tests/example_out.lcm";
  opt.progress = false;
  std::atomic<bool> stop{false};
  REQUIRE(rt.Run(opt, stop) == 0);
  int deltas = 0;
  LogEvent ev;
  for (LogReader r(opt.record_path); r.Next(&ev);) {
    if (ev.channel != "VO_DELTA") continue;
    maploc::vo_delta_t m;
    REQUIRE(m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0);
    CHECK(m.seq == deltas);
    CHECK((m.utime - 1000000) % 200000 == 0);  // the utime of a frame, carried through
    ++deltas;
  }
  // 10 Hz steps over 5 Hz frames: every frame is taken exactly once, every other step is idle.
  CHECK(deltas == 20);
}
