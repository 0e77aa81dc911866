// Bad input through the real `maploc` executable: every case must end with a clear one-line
// error on stderr and a non-zero exit, never a crash or a hang.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include <opencv2/imgcodecs.hpp>

#include "maploc/ground_truth_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/common/build_paths.hpp"

namespace fs = std::filesystem;
using maploc::runtime::LogEvent;
using maploc::runtime::LogReader;
using maploc::runtime::LogWriter;

namespace {
const std::string kBin = std::string(MAPLOC_BINARY_DIR) + "/bin/maploc";
const std::string kData = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06";
const fs::path kTmp = fs::path(MAPLOC_BINARY_DIR) / "tests" / "cli";

struct Result {
  int code = -1;
  bool signalled = false;
  std::string out, err;
};

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

Result Run(const std::string& args) {
  fs::create_directories(kTmp);
  // ctest runs test cases in parallel processes: per-process, per-call capture files.
  static int calls = 0;
  const std::string tag = std::to_string(::getpid()) + "_" + std::to_string(calls++);
  const fs::path out = kTmp / ("stdout_" + tag + ".txt"), err = kTmp / ("stderr_" + tag + ".txt");
  // `timeout` turns a hang into a failure (exit 124) instead of a stuck suite.
  const std::string cmd = "timeout 120 " + kBin + " " + args + " >" + out.string() + " 2>" + err.string();
  const int status = std::system(cmd.c_str());
  Result r;
  r.signalled = WIFSIGNALED(status);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = Slurp(out);
  r.err = Slurp(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

/// The last non-empty line of stderr, and the number of "error:" lines.
std::string ErrorLine(const Result& r, int* count) {
  std::string last, line;
  *count = 0;
  std::istringstream in(r.err);
  while (std::getline(in, line)) {
    if (line.find("error:") != std::string::npos) {
      ++*count;
      last = line;
    }
  }
  return last;
}

void CheckOneLineError(const Result& r, const std::string& must_contain) {
  INFO("stderr: " << r.err);
  CHECK_FALSE(r.signalled);
  CHECK(r.code == 1);
  int n = 0;
  const std::string line = ErrorLine(r, &n);
  CHECK(n == 1);
  CHECK_THAT(line, Catch::StartsWith("maploc ") && Catch::Contains(must_contain));
}

/// A small log converted from the bundled frames (10 frames), made once.
std::string KittiLog() {
  static const std::string path = [] {
    const std::string p = (kTmp / ("kitti10_" + std::to_string(::getpid()) + ".lcm")).string();
    fs::create_directories(kTmp);
    const Result r = Run("kitti2lcm --kitti " + kData + " --out " + p + " --max-frames 10");
    REQUIRE(r.code == 0);
    return p;
  }();
  return path;
}

std::vector<uint8_t> ReadBytes(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
void WriteBytes(const std::string& p, const std::vector<uint8_t>& d) {
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(d.data()), static_cast<std::streamsize>(d.size()));
}
std::string WriteFile(const std::string& name, const std::string& text) {
  fs::create_directories(kTmp);
  const std::string p = (kTmp / name).string();
  std::ofstream(p) << text;
  return p;
}
std::string CameraFromLog(const std::string& name, const std::string& log) {
  return WriteFile(name, "bus: {url: 'memq://'}\nmodules:\n  camera: {log: '" + log + "'}\n");
}
std::string CopyKitti(const std::string& name, int n) {
  const fs::path dir = kTmp / name;
  fs::remove_all(dir);
  fs::create_directories(dir / "image_0");
  fs::create_directories(dir / "image_1");
  fs::copy_file(kData + "/calib.txt", dir / "calib.txt");
  std::ifstream times(kData + "/times.txt");
  std::ofstream out(dir / "times.txt");
  std::string line;
  for (int i = 0; i < n && std::getline(times, line); ++i) out << line << "\n";
  for (int i = 0; i < n; ++i) {
    char f[16];
    std::snprintf(f, sizeof(f), "%06d.png", i);
    fs::copy_file(kData + "/image_0/" + f, dir / "image_0" / f);
    fs::copy_file(kData + "/image_1/" + f, dir / "image_1" / f);
  }
  return dir.string();
}
int CountChannel(const std::string& log, const std::string& channel) {
  int n = 0;
  LogEvent ev;
  for (LogReader r(log); r.Next(&ev);) n += ev.channel == channel;
  return n;
}
}  // namespace

TEST_CASE("cli number options say what they expect, not a range up to the largest double", "[cli]") {
  for (const auto& [args, want] : {std::pair<std::string, std::string>{"run --speed -1", "--speed: expected > 0, got -1"},
                                   {"run --speed fast", "--speed: expected a number > 0, got 'fast'"},
                                   {"bench runtime --rate 0", "--rate: expected > 0, got 0"},
                                   {"bench load --warmup -2", "--warmup: expected >= 0, got -2"}}) {
    const Result r = Run(args);
    INFO(args << " -> stderr: " << r.err);
    CHECK_FALSE(r.signalled);
    CHECK(r.code != 0);
    CHECK_THAT(r.err, Catch::Contains(want));
    CHECK(r.err.size() < 200);  // one line and the --help hint
  }
}

TEST_CASE("cli missing log", "[cli]") {
  const std::string cfg = CameraFromLog("missing.yaml", "/nonexistent/none.lcm");
  CheckOneLineError(Run("run --config " + cfg + " --lockstep"), "/nonexistent/none.lcm cannot be opened");
  CheckOneLineError(Run("top --log /nonexistent/none.lcm --once"), "/nonexistent/none.lcm cannot be opened");
}

TEST_CASE("cli truncated log", "[cli]") {
  auto d = ReadBytes(KittiLog());
  d.resize(d.size() * 2 / 3);
  const std::string p = (kTmp / "truncated.lcm").string();
  WriteBytes(p, d);
  CheckOneLineError(Run("top --log " + p + " --once"), "truncated");
  CheckOneLineError(Run("run --config " + CameraFromLog("trunc.yaml", p) + " --lockstep"), "truncated");
}

TEST_CASE("cli corrupted event mid-log is skipped and counted and the rest replays", "[cli]") {
  const std::string src = KittiLog();
  // Random bytes over the header of the 6th CAMERA_STEREO event.
  int64_t off = -1;
  int frames = 0;
  LogEvent ev;
  for (LogReader r(src); r.Next(&ev);)
    if (ev.channel == "CAMERA_STEREO" && ++frames == 6) off = ev.file_offset;
  REQUIRE(off > 0);
  auto d = ReadBytes(src);
  std::mt19937 rng(1234);
  for (int i = 0; i < 64; ++i) d[static_cast<size_t>(off + i)] = static_cast<uint8_t>(rng());
  d[static_cast<size_t>(off)] = 0x42;  // the sync word is certainly gone
  const std::string p = (kTmp / "corrupted.lcm").string();
  WriteBytes(p, d);
  // Replay the damaged log (lockstep, the camera is replaced by the log): the frames after the
  // damage must still come through; the run reports the damage and exits non-zero.
  const std::string rec = (kTmp / "corrupted_replayed.lcm").string();
  const Result r = Run("run --config " + CameraFromLog("corrupt.yaml", p) + " --replay " + p +
                       " --lockstep --record " + rec + " --no-progress");
  CheckOneLineError(r, "damaged event at byte " + std::to_string(off));
  CHECK(CountChannel(rec, "CAMERA_STEREO") == 9);  // 10 frames, one lost
  CHECK_THAT(r.out, Catch::Contains("1 damaged stretch(es) skipped"));
}

TEST_CASE("cli unknown channel type", "[cli]") {
  const std::string p = (kTmp / "unknown_type.lcm").string();
  {
    LogWriter w(p);
    std::vector<uint8_t> junk(64, 0x5a);  // a fingerprint no maploc type has
    for (int i = 0; i < 3; ++i) w.Write(1000000 + i * 100000, "PING", junk.data(), junk.size());
  }
  const std::string cfg = WriteFile("relay.yaml", "bus: {url: 'memq://'}\nmodules:\n  hop: {type: relay}\n");
  CheckOneLineError(Run("run --config " + cfg + " --replay " + p + " --lockstep --no-progress"),
                    "channel PING: 3 message(s) of an unknown type (fingerprint 0x5a5a5a5a5a5a5a5a)");
}

TEST_CASE("cli wrong fingerprint", "[cli]") {
  // CAMERA_STEREO carrying ground_truth_t: a known type, but not the one the camera reads.
  const std::string p = (kTmp / "wrong_fingerprint.lcm").string();
  {
    LogWriter w(p);
    maploc::ground_truth_t g{};
    g.utime = 1000000;
    std::vector<uint8_t> b(static_cast<size_t>(g.getEncodedSize()));
    g.encode(b.data(), 0, static_cast<int>(b.size()));
    w.Write(g.utime, "CAMERA_STEREO", b.data(), b.size());
  }
  CheckOneLineError(Run("run --config " + CameraFromLog("wrongfp.yaml", p) + " --lockstep"),
                    "channel CAMERA_STEREO carries maploc.ground_truth_t where maploc.stereo_frame_t was expected");
}

TEST_CASE("cli missing calibration file", "[cli]") {
  const std::string dir = CopyKitti("no_calib", 2);
  fs::remove(fs::path(dir) / "calib.txt");
  CheckOneLineError(Run("kitti2lcm --kitti " + dir + " --out " + (kTmp / "x.lcm").string()), "calib.txt");
}

TEST_CASE("cli images of the wrong size", "[cli]") {
  const std::string dir = CopyKitti("wrong_size", 3);
  cv::imwrite(dir + "/image_0/000001.png", cv::Mat(370, 1000, CV_8UC1, cv::Scalar(1)));
  CheckOneLineError(Run("kitti2lcm --kitti " + dir + " --out " + (kTmp / "y.lcm").string()),
                    "image_0/000001.png: image is 1000x370, expected 1226x370");
}

TEST_CASE("cli unknown config key", "[cli]") {
  const std::string cfg = WriteFile("typo.yaml", "modules:\n  camera:\n    kitti: " + kData + "\n    rat_hz: 10\n");
  CheckOneLineError(Run("run --config " + cfg + " --check-config"),
                    "typo.yaml:4: unknown key 'modules.camera.rat_hz' (did you mean 'modules.camera.rate_hz'?)");
}

TEST_CASE("cli print-config shows defaults and check-config passes", "[cli]") {
  const std::string cfg = WriteFile("ok.yaml", "modules:\n  camera:\n    kitti: " + kData + "\n");
  Result r = Run("run --config " + cfg + " --print-config");
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("url: ") && Catch::Contains("stamp: clock") && Catch::Contains("rate_hz: 10"));
  r = Run("run --config " + cfg + " --check-config");
  CHECK(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("ok (modules: camera)"));
}

TEST_CASE("cli param override sets a key as if the file had it and names --param in errors", "[cli]") {
  const std::string cfg = WriteFile("param.yaml", "modules:\n  camera:\n    kitti: " + kData + "\n");
  Result r = Run("run --config " + cfg + " --param modules.camera.rate_hz=5 --print-config");
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("rate_hz: 5"));
  // The printed config is accepted back by --config.
  const std::string printed = WriteFile("param_printed.yaml", r.out);
  r = Run("run --config " + printed + " --check-config");
  CHECK(r.code == 0);
  CheckOneLineError(Run("run --config " + cfg + " --param modules.camera.rat_hz=5 --check-config"),
                    "--param modules.camera.rat_hz=5: unknown key 'modules.camera.rat_hz' (did you mean "
                    "'modules.camera.rate_hz'?)");
  CheckOneLineError(Run("run --config " + cfg + " --param modules.camera.rate_hz=fast --check-config"),
                    "--param modules.camera.rate_hz: expected a number, got 'fast'");
}

TEST_CASE("cli lockstep replay of a kitti log is bit-identical across runs", "[cli]") {
  const std::string cfg = WriteFile("replay.yaml",
                                    "bus: {url: 'memq://'}\nmodules:\n  camera: {log: unused.lcm}\n"
                                    "  hop: {type: relay}\n  ping: {count: 20, enabled: false}\n");
  std::vector<uint8_t> out[2];
  for (int i = 0; i < 2; ++i) {
    const std::string rec = (kTmp / ("replay_" + std::to_string(i) + ".lcm")).string();
    const Result r = Run("run --config " + cfg + " --replay " + KittiLog() + " --lockstep --no-progress --record " + rec);
    INFO(r.err);
    REQUIRE(r.code == 0);
    out[i] = ReadBytes(rec);
  }
  REQUIRE(out[0].size() > 1000000);  // ten stereo pairs
  CHECK(out[0] == out[1]);
}

TEST_CASE("cli help of every command carries an example", "[cli]") {
  for (const char* cmd : {"run", "kitti2lcm", "top", "spy", "bench runtime"}) {
    const Result r = Run(std::string(cmd) + " --help");
    INFO(cmd);
    CHECK(r.code == 0);
    CHECK_THAT(r.out, Catch::Contains("Example: maploc") || Catch::Contains("Example: taskset"));
  }
}

TEST_CASE("cli spy builds a launcher command with our jar", "[cli]") {
  if (!fs::exists(fs::path(MAPLOC_BINARY_DIR) / "share/java/maploc_lcmtypes.jar")) {
    WARN("no JDK at build time: the lcm-spy jar was not built");  // scripts/setup installs one
    return;
  }
  const Result r = Run("spy --print-command --url memq://");
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("maploc_lcmtypes.jar") && Catch::Contains("lcm-spy -l memq://"));
}

TEST_CASE("cli replay in real time at speed 8 delivers every frame in order", "[cli]") {
  // Threaded replay through the bus into a relay-free pipeline; the recording must hold every
  // logged frame once, in order (no timing is asserted).
  const std::string cfg = WriteFile("speed.yaml", "bus: {url: 'memq://'}\nmodules:\n  camera: {log: unused.lcm}\n"
                                                  "  hop: {type: relay}\n");
  const std::string rec = (kTmp / "speed8.lcm").string();
  const Result r = Run("run --config " + cfg + " --replay " + KittiLog() + " --speed 8 --no-progress --record " + rec);
  INFO(r.err);
  REQUIRE(r.code == 0);
  std::vector<int64_t> utimes;
  LogEvent ev;
  for (LogReader lr(rec); lr.Next(&ev);)
    if (ev.channel == "CAMERA_STEREO") utimes.push_back(ev.timestamp_us);
  CHECK(utimes.size() == 10);
  CHECK(std::is_sorted(utimes.begin(), utimes.end()));
  CHECK_THAT(r.out, Catch::Contains("10 events replayed") || Catch::Contains("events replayed"));
}

// On-road labels from the map (placedb build --osm --gps): the bundled drive is a car on public
// residential streets, so every GNSS fix lies within a road half-width (~3 m) plus the RTK
// antenna lever arm (~1 m) of a drivable centre-line: 5 m must label every node on-road. A
// threshold far below the antenna-to-camera lever arm of the KITTI car (~0.3-1 m) and the OSM
// centre-line accuracy labels (almost) none.
TEST_CASE("cli placedb build labels nodes on-road from the OSM map", "[cli][placerec]") {
  const std::string common = "placedb build --kitti " + kData + " --spacing 2 --osm " + kData +
                             "/kitti_06.osm --gps " + kData + "/gps.csv --out " + (kTmp / "onroad.pdb").string();
  const Result wide = Run(common + " --road-distance 5");
  REQUIRE(wide.code == 0);
  REQUIRE_THAT(wide.out, Catch::Matches("[\\s\\S]*on-road ([0-9]+) of \\1\\b[\\s\\S]*"));
  const Result tight = Run(common + " --road-distance 0.001");
  REQUIRE(tight.code == 0);
  REQUIRE_THAT(tight.out, Catch::Contains("on-road 0 of "));
  const Result no_gps = Run("placedb build --kitti " + kData + " --osm " + kData + "/kitti_06.osm --out " +
                            (kTmp / "x.pdb").string());
  REQUIRE(no_gps.code == 1);
  REQUIRE_THAT(no_gps.err, Catch::Contains("--osm needs --gps"));
}

TEST_CASE("cli bench placerec on other data skips the published matrices that do not fit it", "[cli][placerec]") {
  // A 6 x 6 data set of real frames (KITTI 06, left camera): query i is frame 2i, reference j frame
  // 2j + 1, so query i matches reference i. The bundled published matrix is VPR-Bench Corridor's,
  // 111 x 111: it belongs to other data and must be skipped, not applied.
  const fs::path q = kTmp / "vpr_other" / "query", r = kTmp / "vpr_other" / "ref";
  fs::remove_all(kTmp / "vpr_other");
  fs::create_directories(q);
  fs::create_directories(r);
  std::ofstream gt(kTmp / "vpr_other" / "gt.csv");
  gt << "query_index,matching_ref_indices\n";
  for (int i = 0; i < 6; ++i) {
    char src_q[32], src_r[32];
    std::snprintf(src_q, sizeof(src_q), "/image_0/%06d.png", 2 * i);
    std::snprintf(src_r, sizeof(src_r), "/image_0/%06d.png", 2 * i + 1);
    fs::copy_file(kData + src_q, q / (std::to_string(i) + ".png"));
    fs::copy_file(kData + src_r, r / (std::to_string(i) + ".png"));
    gt << i << "," << i << "\n";
  }
  gt.close();
  const std::string scores = std::string(MAPLOC_SOURCE_DIR) + "/tests/data/placerec";
  const Result res = Run("bench placerec --query " + q.string() + " --ref " + r.string() + " --gt " +
                         (kTmp / "vpr_other" / "gt.csv").string() + " --scores " + scores + " --no-timing");
  INFO(res.out << res.err);
  REQUIRE(res.code == 0);
  REQUIRE_THAT(res.out, Catch::Contains("do not fit these 6 queries x 6 references") && Catch::Contains("HOG 111x111"));
  REQUIRE_THAT(res.out, !Catch::Contains("VPR-Bench matrix"));
  REQUIRE_THAT(res.out, Catch::Contains("RESULT {"));
}

TEST_CASE("cli bench graph --anchor-gtsam without a usable Python is one error line naming the pip install",
          "[cli][graph]") {
  const std::string g2o = WriteFile("anchor.g2o",
                                    "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nVERTEX_SE2 2 2 0 0\n"
                                    "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 1 2 1 0 0 1 0 0 1 0 1\n"
                                    "EDGE_SE2 0 2 2.1 0 0 1 0 0 1 0 1\n");
  // Without the flag the benchmark needs no Python at all.
  const Result plain = Run("bench graph " + g2o + " --repeats 1");
  INFO(plain.out << plain.err);
  CHECK(plain.code == 0);
  CHECK_THAT(plain.out, !Catch::Contains("gtsam"));

  const Result missing = Run("bench graph " + g2o + " --anchor-gtsam " + (kTmp / "no_such_python").string());
  CheckOneLineError(missing, "no_such_python' not found");
  CHECK(missing.out.empty());  // checked before the table: nothing else is printed

  // A Python that cannot see any site-packages, so `import gtsam` fails wherever it is installed.
  const std::string python = WriteFile("python_no_site", "#!/bin/sh\nexec python3 -I -S \"$@\"\n");
  fs::permissions(python, fs::perms::owner_all);
  const Result no_module = Run("bench graph " + g2o + " --anchor-gtsam " + python);
  CheckOneLineError(no_module, "pip install gtsam==4.3.0");
  CHECK(no_module.out.empty());
}

TEST_CASE("cli graph-perturb and bench graph --perturb: bad arguments are one error line", "[cli][graph]") {
  const std::string g2o = WriteFile("perturb_in.g2o",
                                    "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nVERTEX_SE2 2 2 0 0\n"
                                    "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 1 2 1 0 0 1 0 0 1 0 1\n"
                                    "EDGE_SE2 0 2 2.1 0 0 1 0 0 1 0 1\n");
  const std::string out = (kTmp / "perturb_out.g2o").string();
  CheckOneLineError(Run("graph-perturb " + g2o + " " + out + " --heading-sigma -1"),
                    "--heading-sigma -1: expected a heading sigma >= 0 [deg]");
  CheckOneLineError(Run("graph-perturb " + g2o + " " + (kTmp / "perturb_out.txt").string() + " --heading-sigma 1"),
                    "OUT must be a .g2o file");
  CheckOneLineError(Run("graph-perturb /nonexistent/in.g2o " + out + " --heading-sigma 1"), "/nonexistent/in.g2o");
  CheckOneLineError(Run("graph-perturb " + g2o + " /nonexistent/dir/out.g2o --heading-sigma 1"),
                    "/nonexistent/dir/out.g2o");
  CheckOneLineError(Run("bench graph " + g2o + " --perturb 1,-2 --repeats 1"), "--perturb -2: expected heading sigmas");
  // A good call writes a file that reads back with the same edges, and the bench runs the copies.
  const Result ok = Run("graph-perturb " + g2o + " " + out + " --heading-sigma 5 --seed 3");
  INFO(ok.out << ok.err);
  CHECK(ok.code == 0);
  CHECK_THAT(ok.out, Catch::Contains("2 chain steps"));
  const Result bench = Run("bench graph " + g2o + " --perturb 0,5 --repeats 1");
  INFO(bench.out << bench.err);
  CHECK(bench.code == 0);
  CHECK_THAT(bench.out, Catch::Contains("perturb_in+h0s1") && Catch::Contains("perturb_in+h5s1") &&
                            Catch::Contains("\"perturb_heading_deg\": 5"));
}

namespace {
/// A stand-in for the LIBVISO2 runner (same command line: DIR f cu cv base N OUT): a shell script.
std::string FakeRunner(const std::string& name, const std::string& body) {
  const std::string p = WriteFile(name, "#!/bin/sh\n" + body + "\n");
  fs::permissions(p, fs::perms::owner_all);
  return p;
}
}  // namespace

TEST_CASE("cli bench vo --anchor-viso2 names a missing or failing runner in one error line", "[cli][vo]") {
  const std::string bench = "bench vo --kitti " + kData + " --frames 3 --repeat 1 --anchor-viso2 ";
  CheckOneLineError(Run(bench + "/nonexistent/viso2_runner"), "--anchor-viso2 /nonexistent/viso2_runner: no such file");
  const std::string failing = FakeRunner("viso2_fail.sh", "echo \"cannot read $1\" >&2; exit 3");
  CheckOneLineError(Run(bench + failing), failing + ": exited with status 3 (stderr: cannot read " + kData + ")");
  const std::string silent = FakeRunner("viso2_silent.sh", "exit 0");
  CheckOneLineError(Run(bench + silent), "no 'median_ms X drift_pct Y' line");
  const std::string short_out = FakeRunner("viso2_short.sh", "head -n 2 \"$1/poses.txt\" > \"$7\"; echo median_ms 1 drift_pct 0");
  CheckOneLineError(Run(bench + short_out), "wrote 2 poses for 3 frames");
  CheckOneLineError(Run(bench + silent + " --upscale 640x480"), "drop --upscale");
  CheckOneLineError(Run(bench + silent + " --mono"), "drop --mono");
}

TEST_CASE("cli bench vo --anchor-viso2 adds the runner's time, drift and the ratios to RESULT", "[cli][vo]") {
  // The stand-in writes the ground truth with translations 1 % too long: a non-zero drift that the
  // bench must compute from the poses (the stand-in prints a drift of 99 % that must not be used).
  const std::string runner = FakeRunner(
      "viso2_ok.sh", "head -n \"$6\" \"$1/poses.txt\" | awk '{$4*=1.01; $8*=1.01; $12*=1.01; print}' > \"$7\"\n"
                     "echo median_ms 20.000 drift_pct 99.000 end_error_m 0 path_m 0");
  const Result r = Run("bench vo --kitti " + kData + " --frames 20 --repeat 1 --anchor-viso2 " + runner);
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("LIBVISO2 anchor: " + runner + " on the same 20 frames"));
  CHECK_THAT(r.out, Catch::Contains("\"viso2_median_ms\": 20,") && Catch::Contains("\"time_ratio_vs_viso2\": "));
  CHECK_THAT(r.out, Catch::Matches("[\\s\\S]*\"viso2_drift_pct\": 0\\.[0-9]+,[\\s\\S]*"));
  CHECK_THAT(r.out, Catch::Matches("[\\s\\S]*\"drift_ratio_vs_viso2\": [0-9][0-9.e+-]*\\}\\s*"));
}

TEST_CASE("cli a binary g2o file is named in one error line of printable text", "[cli][graph]") {
  // Terminal control codes (ESC [2J clears the screen) and high bytes where a tag should stand.
  const std::string bin = WriteFile("binary.g2o", "\x1b[2J\x9b\xff\x01VERTEX\x07 1 2 3\n");
  const Result r = Run("bench graph " + bin + " --repeats 1");
  CheckOneLineError(r, "binary.g2o:1: \\x1b[2J\\x9b\\xff\\x01VERTEX\\x07: unknown tag");
  for (char c : r.err) CHECK(((c >= 0x20 && c < 0x7f) || c == '\n'));
}

TEST_CASE("cli a phase_ms outside the module's period is one error line naming the key", "[cli]") {
  // A 10 Hz module has a 100 ms period, so a phase of 100 ms or more is no phase.
  fs::create_directories(kTmp);
  const std::string cfg = (kTmp / "phase.yaml").string();
  std::ofstream(cfg) << "bus: {url: 'memq://'}\nmodules:\n  ping: {rate_hz: 10, phase_ms: 100}\n";
  CheckOneLineError(Run("run --config " + cfg + " --check-config"), "phase_ms");
  std::ofstream(cfg) << "bus: {url: 'memq://'}\nmodules:\n  ping: {rate_hz: 10, phase_ms: 99}\n";
  CHECK(Run("run --config " + cfg + " --check-config").code == 0);
}
