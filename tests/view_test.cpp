// `maploc view`: what the view keeps from the messages (bounded particles and trails, frames
// moved into the map frame, bad bytes counted) and the server's answers to raw HTTP requests,
// bad ones included (unknown paths, traversal, oversized headers), sent over a plain socket.
#include <catch2/catch.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <system_error>
#include <thread>

#include <fmt/format.h>

#include "maploc/common/build_paths.hpp"
#include "maploc/common/error.hpp"
#include "maploc/landmark_tracks_t.hpp"
#include "maploc/map/map.hpp"
#include "maploc/module_stats_t.hpp"
#include "maploc/particles_t.hpp"
#include "maploc/place_match_t.hpp"
#include "maploc/pose_mcl_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "view_server.hpp"
#include "view_state.hpp"

namespace fs = std::filesystem;
using namespace maploc;
using view::ViewParams;
using view::ViewState;

namespace {

template <class Msg>
std::vector<uint8_t> Encode(const Msg& m) {
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

template <class Msg>
bool Feed(ViewState* s, const std::string& channel, const Msg& m, int64_t t_us = 0) {
  const auto b = Encode(m);
  return s->Observe(channel, b.data(), b.size(), t_us);
}

pose_mcl_t Pose(int32_t seq, double x, double y, double heading_rad) {
  pose_mcl_t m{};
  m.utime = 1'000'000 + seq * 100'000;
  m.seq = seq;
  m.state = pose_mcl_t::STATE_OK;
  m.x = x, m.y = y, m.heading_rad = heading_rad;
  m.cov[0] = m.cov[4] = 1.0, m.cov[8] = 0.01;
  return m;
}

particles_t Particles(int n) {
  particles_t m{};
  m.total = m.num = n;
  for (int i = 0; i < n; ++i) {
    m.x.push_back(static_cast<float>(i)), m.y.push_back(0), m.heading.push_back(0), m.scale.push_back(1);
    m.weight.push_back(1.0f / static_cast<float>(n));
  }
  return m;
}

}  // namespace

TEST_CASE("the particle cloud is decimated to at most max_particles, evenly") {
  ViewParams p;
  p.max_particles = 300;
  ViewState s(p);
  REQUIRE(Feed(&s, "PARTICLES", Particles(1000)));
  // One stride k = ceil(n / max): n / k points, which is <= max and > max / 2 for n >= max.
  CHECK(s.num_particles_drawn() <= 300);
  CHECK(s.num_particles_drawn() > 150);
  CHECK(s.particles_total() == 1000);
  REQUIRE(Feed(&s, "PARTICLES", Particles(120)));  // fewer than the bound: all of them
  CHECK(s.num_particles_drawn() == 120);
}

TEST_CASE("trails keep their spacing, stay bounded and reach pages incrementally") {
  ViewParams p;
  p.trail_min_step_m = 0.25;
  p.max_trail_points = 50;
  ViewState s(p);
  view::TrailCursor page;
  // 100 m along x in 0.1 m steps.
  for (int i = 0; i <= 1000; ++i) REQUIRE(Feed(&s, "POSE_MCL", Pose(i, 0.1 * i, 0, 0)));
  const view::Trail& t = s.trail(0);
  const size_t n = t.xy.size() / 2;
  CHECK(n <= 50);
  CHECK(n >= 25);  // thinned by 2 at most once past the bound
  for (size_t i = 1; i < n; ++i) CHECK(t.xy[2 * i] - t.xy[2 * i - 2] >= 0.25f - 1e-4f);
  CHECK(t.xy.front() == Approx(0.0));        // the thinned trail keeps its start ...
  CHECK(t.xy[2 * n - 2] >= 100.0 - 2 * 0.25 * 64);  // ... and reaches towards the newest pose
  CHECK(t.generation > 0);

  std::string f1 = s.Frame(&page, 0, "");
  CHECK(f1.find("\"mcl\":{\"reset\":true") != std::string::npos);
  std::string f2 = s.Frame(&page, 0, "");  // nothing new: an empty, non-reset increment
  CHECK(f2.find("\"mcl\":{\"reset\":false,\"xy\":[]}") != std::string::npos);
  REQUIRE(Feed(&s, "POSE_MCL", Pose(2000, 200.0, 0, 0)));
  std::string f3 = s.Frame(&page, 0, "");
  CHECK(f3.find("\"mcl\":{\"reset\":false,\"xy\":[200.00,0.00]}") != std::string::npos);
  s.Clear();  // a seek: the page must drop its trail
  CHECK(s.Frame(&page, 0, "").find("\"mcl\":{\"reset\":true,\"xy\":[]}") != std::string::npos);
}

TEST_CASE("landmarks are moved from the odometry frame into the map frame with their covariance") {
  ViewState s;
  REQUIRE(Feed(&s, "POSE_MCL", Pose(1, 10.0, 5.0, M_PI / 2)));
  landmark_tracks_t lm{};
  lm.odom_x = 2.0, lm.odom_y = 0.0, lm.odom_heading = 0.0;
  lm.num = 1;
  lm.track_id = {7};
  lm.x = {3.0}, lm.y = {1.0};  // (1, 1) ahead-left of the vehicle
  lm.cov = {{4.0f, 0.0f, 1.0f}};
  lm.x_body = {0}, lm.y_body = {0}, lm.existence = {1}, lm.class_id = {0}, lm.width = {0.3f}, lm.hits = {3};
  REQUIRE(Feed(&s, "LANDMARK_TRACKS", lm));
  REQUIRE(s.landmarks().size() == 1);
  const view::DrawPoint& q = s.landmarks()[0];
  // Vehicle at (10, 5) heading north: ahead-left (1, 1) is (-1, +1) in the map.
  CHECK(q.x == Approx(9.0).margin(1e-5));
  CHECK(q.y == Approx(6.0).margin(1e-5));
  // Rotating by 90 deg swaps the variances.
  CHECK(q.cxx == Approx(1.0).margin(1e-5));
  CHECK(q.cyy == Approx(4.0).margin(1e-5));
  CHECK(q.cxy == Approx(0.0).margin(1e-5));
  CHECK(q.id == 7);
}

TEST_CASE("bytes that do not decode are counted, never drawn, and non-finite numbers are JSON null") {
  ViewState s;
  auto b = Encode(Pose(1, 1, 2, 0));
  CHECK_FALSE(s.Observe("POSE_MCL", b.data(), b.size() - 3, 0));
  CHECK(s.counts().undecodable == 1);
  CHECK_FALSE(s.mcl().valid);
  CHECK_FALSE(s.Observe("CAMERA_STEREO", b.data(), b.size(), 0));  // not a drawn channel
  pose_mcl_t m = Pose(2, 1, 2, 0);
  m.cov[0] = std::nan("");
  REQUIRE(Feed(&s, "POSE_MCL", m));
  view::TrailCursor c;
  const std::string f = s.Frame(&c, 0, "");
  CHECK(f.find("\"cov\":[null,") != std::string::npos);
  CHECK(f.find("nan") == std::string::npos);
}

TEST_CASE("place matches: no-match messages are not drawn, the newest max_place_matches are kept") {
  ViewParams p;
  p.max_place_matches = 5;
  ViewState s(p);
  place_match_t m{};
  m.node_id = -1;
  REQUIRE(Feed(&s, "PLACE_MATCH", m));
  CHECK(s.num_place_matches() == 0);
  for (int i = 0; i < 12; ++i) {
    m.node_id = i, m.x = i, m.confidence = 0.5f;
    REQUIRE(Feed(&s, "PLACE_MATCH", m));
  }
  CHECK(s.num_place_matches() == 5);
  CHECK(s.counts().place_match == 13);
}

TEST_CASE("module health: drops summed over inputs, stale inputs named, silent modules flagged") {
  ViewParams p;
  p.stale_input_ms = 1000;
  p.stats_timeout_s = 3;
  ViewState s(p);
  module_stats_t m{};
  m.module = "mcl";
  m.period_ms = 100;
  m.steps = 50;
  m.deadline_misses = 2;
  m.step_p99_ms = 12.5f;
  m.num_inputs = 2;
  m.inputs.resize(2);
  m.inputs[0].channel = "VO_DELTA", m.inputs[0].received = 50, m.inputs[0].dropped = 3, m.inputs[0].age_ms = 40;
  m.inputs[1].channel = "PLACE_MATCH", m.inputs[1].received = 4, m.inputs[1].dropped = 1,
  m.inputs[1].age_ms = 2500;
  REQUIRE(Feed(&s, "STATS_MCL", m, 10'000'000));
  const view::ModuleHealth& h = s.health().at("mcl");
  CHECK(h.drops == 4);
  CHECK(h.deadline_misses == 2);
  CHECK(h.stale_inputs == "PLACE_MATCH (2500 ms)");
  view::TrailCursor c;
  CHECK(s.Frame(&c, 11'000'000, "").find("\"silent\":false") != std::string::npos);
  CHECK(s.Frame(&c, 14'000'001, "").find("\"silent\":true") != std::string::npos);
}

// ---- the server over raw sockets ---------------------------------------------------------------

namespace {

// Sends `request` as is and returns everything the server answers until it closes (or 5 s).
std::string Raw(int port, const std::string& request, size_t stop_after = 0) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  REQUIRE(fd >= 0);
  timeval tv{5, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  REQUIRE(connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
  size_t sent = 0;
  while (sent < request.size()) {
    const ssize_t n = send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;  // the server may close early on an oversized request
    sent += static_cast<size_t>(n);
  }
  std::string out;
  char buf[4096];
  for (;;) {
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    out.append(buf, static_cast<size_t>(n));
    if (stop_after > 0 && out.size() >= stop_after) break;
  }
  close(fd);
  return out;
}

int Status(const std::string& response) {
  if (response.rfind("HTTP/1.", 0) != 0 || response.size() < 12) return -1;
  return std::stoi(response.substr(9, 3));
}

std::string Get(const std::string& target, const std::string& headers = "") {
  return "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n" + headers + "\r\n";
}

// Its log lives in a folder of its own process: ctest runs the test cases that use it as parallel
// processes, and each writes the log.
struct ServerFixture {
  fs::path dir = fs::path(MAPLOC_BINARY_DIR) / "tests" / ("view_" + std::to_string(getpid()));
  std::unique_ptr<view::ViewServer> server;
  std::thread serving;
  int port = -1;
  ServerFixture() {
    fs::create_directories(dir);
    const std::string log = (dir / "poses.lcm").string();
    {
      runtime::LogWriter w(log);
      for (int i = 0; i < 20; ++i) {
        const auto b = Encode(Pose(i, i * 1.0, 0, 0));
        w.Write(1'000'000 + i * 100'000, "POSE_MCL", b.data(), b.size());
      }
    }
    view::ViewOptions o;
    o.log = log;
    o.port = 0;
    server = std::make_unique<view::ViewServer>(o);
    port = server->Bind();
    serving = std::thread([this] { server->Serve(); });
  }
  ~ServerFixture() {
    server->Stop();
    serving.join();
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

}  // namespace

TEST_CASE("the server answers its own paths and 4xx to everything else, never a file from disk") {
  ServerFixture f;
  const std::string page = Raw(f.port, Get("/"));
  CHECK(Status(page) == 200);
  CHECK(page.find("<title>maploc view</title>") != std::string::npos);
  CHECK(page.find("Content-Security-Policy: default-src 'none'") != std::string::npos);
  CHECK(Status(Raw(f.port, Get("/app.js"))) == 200);
  CHECK(Status(Raw(f.port, Get("/api/map"))) == 200);

  for (const std::string target :
       {"/nope", "/../etc/passwd", "/../../../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/app.js/../../etc/passwd",
        "//etc/passwd", "/..%2f..%2fetc%2fpasswd", "/index.html%00.js", "/assets/app.js", "/api/../CMakeLists.txt",
        "/.git/config", "*"}) {
    INFO(target);
    const std::string r = Raw(f.port, Get(target));
    CHECK(Status(r) >= 400);
    CHECK(Status(r) < 500);
    CHECK(r.find("root:") == std::string::npos);
    CHECK(r.find("[core]") == std::string::npos);
  }
  CHECK(Status(Raw(f.port, "POST /index.html HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Length: 0\r\n\r\n")) ==
        404);
  CHECK(Status(Raw(f.port, "BREW / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")) == 400);
  CHECK(Status(Raw(f.port, "garbage\r\n\r\n")) == 400);
}

TEST_CASE("oversized request lines and headers get 4xx") {
  ServerFixture f;
  // One header line longer than httplib's 8 KiB line limit.
  const std::string long_line = Raw(f.port, Get("/", "X-Big: " + std::string(20000, 'a') + "\r\n"));
  CHECK(Status(long_line) >= 400);
  CHECK(Status(long_line) < 500);
  // Many lines, each short, 50 kB in total: over ViewOptions::max_header_bytes (16 kB).
  std::string many;
  for (int i = 0; i < 100; ++i) many += "X-H" + std::to_string(i) + ": " + std::string(500, 'b') + "\r\n";
  CHECK(Status(Raw(f.port, Get("/", many))) == 431);
  // A request target longer than the 8 KiB URI limit.
  CHECK(Status(Raw(f.port, Get("/" + std::string(10000, 'c')))) == 414);
  // The server is still there.
  CHECK(Status(Raw(f.port, Get("/"))) == 200);
}

TEST_CASE("the event stream sends frames and the player takes play, pause, speed and seek") {
  ServerFixture f;
  const std::string ev = Raw(f.port, Get("/api/events"), 600);
  CHECK(Status(ev) == 200);
  CHECK(ev.find("Content-Type: text/event-stream") != std::string::npos);
  CHECK(ev.find("data: {\"live\":false,") != std::string::npos);
  auto post = [&](const std::string& q) {
    return Raw(f.port, "POST /api/control?" + q + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Length: 0\r\n\r\n");
  };
  const std::string paused = post("pause");
  CHECK(Status(paused) == 200);
  CHECK(paused.find("\"playing\":false") != std::string::npos);
  const std::string seek = post("seek=1.0");  // the log spans 1.9 s
  CHECK(Status(seek) == 200);
  CHECK(seek.find("\"t_rel_s\":1.000") != std::string::npos);
  CHECK(Status(post("speed=4")) == 200);
  CHECK(Status(post("seek=5")) == 400);    // past the end
  CHECK(Status(post("seek=abc")) == 400);  // not a number
  CHECK(Status(post("speed=0")) == 400);
  CHECK(Status(post("rewind")) == 400);
  const std::string status = Raw(f.port, Get("/api/status"));
  CHECK(status.find("\"pose_mcl\":11") != std::string::npos);  // poses at 0.0 .. 1.0 s
}

TEST_CASE("the view refuses to start on a bad log or address, naming it") {
  view::ViewOptions o;
  o.log = (fs::path(MAPLOC_BINARY_DIR) / "tests" / "view" / "missing.lcm").string();
  CHECK_THROWS_WITH(view::ViewServer(o), Catch::Contains("missing.lcm"));
  ServerFixture f;  // writes poses.lcm
  o.log = (f.dir / "poses.lcm").string();
  o.bind = "192.0.2.1";  // TEST-NET-1: not an address of this machine
  view::ViewServer s(o);
  CHECK_THROWS_WITH(s.Bind(), Catch::Contains("cannot listen on 192.0.2.1"));
  o.bind = "127.0.0.1";
  o.map_osm = "nowhere.osm";
  CHECK_THROWS_WITH(view::ViewServer(o), Catch::Contains("nowhere.osm"));
}

TEST_CASE("the roads are drawn in the filter's map frame (the projection map::Map::Compile uses)") {
  const std::string osm = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/kitti_06.osm";
  size_t n = 0;
  const std::string j = view::RoadsJson(osm, &n);
  const map::Map m = map::Map::Compile(osm, map::MapParams());
  size_t ways = 0;
  for (const map::RoadWay& w : m.roads().ways()) ways += w.num_segments > 0 ? 1 : 0;
  CHECK(n == ways);
  // Every segment start of the filter's network appears in the JSON at the printed 0.1 m.
  for (size_t i = 0; i < m.roads().segments().size(); i += 17) {
    const Eigen::Vector2d& p = m.roads().segments()[i].p_a;
    const std::string xy = fmt::format("{:.1f},{:.1f}", p.x(), p.y());
    INFO(xy);
    CHECK(j.find(xy) != std::string::npos);
  }
  CHECK_THROWS_WITH(view::RoadsJson("nowhere.osm", &n), Catch::Contains("nowhere.osm"));
}
