#include "view_server.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>

#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/map/map.hpp"
#include "maploc/runtime/bus.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "view_assets.hpp"

// Last: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace maploc::view {

// ---- LogPlayer ------------------------------------------------------------------------------

LogPlayer::LogPlayer(const std::string& path) {
  runtime::LogReader r(path);
  runtime::LogEvent ev;
  while (r.Next(&ev)) {
    if (!IsViewChannel(ev.channel)) continue;
    events_.push_back(Event{ev.timestamp_us, ev.channel, std::move(ev.data)});
    ev.data = {};
  }
  events_in_file_ = r.events();
  problems_ = r.first_problem();
  if (events_.empty())
    throw Error(path + ": no message the view draws (POSE_MCL, PARTICLES, POSE_SMOOTHED, GROUND_TRUTH, PLACE_MATCH, "
                "LANDMARK_TRACKS, MAP_UPDATE, STATS_*) among its " + std::to_string(r.events()) +
                " events: is it a recording of `maploc run`?");
  // lcm-logger stamps receive times, which are monotonic per log; keep the file order and make
  // the clock monotonic so a reordered stretch cannot stall playback.
  int64_t t = events_.front().t_us;
  for (Event& e : events_) e.t_us = t = std::max(t, e.t_us);
  start_us_ = clock_us_ = events_.front().t_us;
  end_us_ = events_.back().t_us;
}

void LogPlayer::FeedUpTo(int64_t t_us, ViewState* state) {
  while (next_ < events_.size() && events_[next_].t_us <= t_us) {
    const Event& e = events_[next_++];
    state->Observe(e.channel, e.data.data(), e.data.size(), e.t_us);
  }
}

void LogPlayer::Advance(int64_t real_dt_us, ViewState* state) {
  if (!playing_) return;
  clock_us_ += static_cast<int64_t>(std::llround(static_cast<double>(real_dt_us) * speed_));
  if (clock_us_ >= end_us_) {
    clock_us_ = end_us_;
    playing_ = false;  // stays on the last frame; seek or play starts again
  }
  FeedUpTo(clock_us_, state);
}

void LogPlayer::Seek(double t_rel_s, ViewState* state) {
  const int64_t target = start_us_ + static_cast<int64_t>(std::llround(t_rel_s * 1e6));
  state->Clear();
  next_ = 0;
  clock_us_ = std::min(std::max(target, start_us_), end_us_);
  FeedUpTo(clock_us_, state);
}

// ---- ViewServer -----------------------------------------------------------------------------

namespace {
// Security headers on every response: the page may talk to this server only (the robot has no
// internet and the view must not send its data elsewhere).
void Harden(httplib::Response& res) {
  res.set_header("Content-Security-Policy",
                 "default-src 'none'; script-src 'self'; style-src 'unsafe-inline'; connect-src 'self'; img-src 'self'");
  res.set_header("X-Content-Type-Options", "nosniff");
  res.set_header("Cache-Control", "no-store");
}
}  // namespace

ViewServer::ViewServer(const ViewOptions& options) : o_(options), state_(options.params) {
  if (!(o_.rate_hz > 0 && o_.rate_hz <= 60)) throw Error(fmt::format("--rate {}: expected (0, 60] Hz", o_.rate_hz));
  if (!(o_.speed > 0 && o_.speed <= 100)) throw Error(fmt::format("--speed {}: expected (0, 100]", o_.speed));
  if (o_.port < 0 || o_.port > 65535) throw Error(fmt::format("--port {}: expected 0..65535", o_.port));
  std::string osm = o_.map_osm;
  if (!o_.log.empty()) {
    player_ = std::make_unique<LogPlayer>(o_.log);
    player_->SetSpeed(o_.speed);
    // The map: --map, else the filter's OSM from the run's CONFIG (paths relative to where the
    // run was started, normally the project root).
    if (osm.empty()) {
      ViewState probe;
      for (const LogPlayer::Event& e : player_->events())
        if (e.channel == "CONFIG") probe.Observe(e.channel, e.data.data(), e.data.size(), e.t_us);
      osm = probe.config_osm();
      if (!osm.empty() && !std::filesystem::exists(osm)) {
        std::fprintf(stderr, "maploc view: the log's CONFIG names the map %s, not found from here: no roads (pass --map)\n",
                     osm.c_str());
        osm.clear();
      }
    }
  } else {
    bus_ = std::make_unique<runtime::Bus>(o_.url);
  }
  if (!osm.empty()) LoadMap(osm);
  http_ = std::make_unique<httplib::Server>();
  SetupRoutes();
}

ViewServer::~ViewServer() {
  Stop();
  if (ticker_.joinable()) ticker_.join();
  if (live_.joinable()) live_.join();
}

std::string RoadsJson(const std::string& osm, size_t* num_roads) {
  if (!std::filesystem::exists(osm)) throw Error(osm + ": OSM extract not found (--map)");
  size_t n = 0;
  // The road network only, projected as map::Map::Compile does (origin = centre of the extract's
  // bounding box, default projection parameters): the filter's map frame without its distance
  // raster, which the view does not need (tens of MB for a KITTI extract).
  const map::MapParams mp;
  const map::OsmExtract extract = map::LoadOsm(osm, mp.osm);
  const map::LatLon centre{0.5 * (extract.min_ll.lat_deg + extract.max_ll.lat_deg),
                           0.5 * (extract.min_ll.lon_deg + extract.max_ll.lon_deg)};
  const map::RoadNetwork roads = map::RoadNetwork::Build(extract, map::Projection::Create(mp.projection, centre));
  // One polyline per way, 0.1 m resolution: what the page draws, sent once.
  std::string j = "{\"roads\":[";
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  bool first_way = true;
  for (const map::RoadWay& w : roads.ways()) {
    if (w.num_segments <= 0) continue;
    j += first_way ? "[" : ",[";
    first_way = false;
    for (int k = 0; k <= w.num_segments; ++k) {
      const map::RoadSegment& s = roads.segments()[static_cast<size_t>(w.first_segment + std::min(k, w.num_segments - 1))];
      const Eigen::Vector2d& p = k < w.num_segments ? s.p_a : s.p_b;
      fmt::format_to(std::back_inserter(j), "{}{:.1f},{:.1f}", k > 0 ? "," : "", p.x(), p.y());
      x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y()), x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
    }
    j += ']';
    ++n;
  }
  if (n == 0) x0 = y0 = x1 = y1 = 0;
  std::string name = std::filesystem::path(osm).filename().string();
  for (char& c : name)
    if (c == '"' || c == '\\' || static_cast<unsigned char>(c) < 0x20) c = '_';  // stays a JSON string
  fmt::format_to(std::back_inserter(j), "],\"bbox\":[{:.1f},{:.1f},{:.1f},{:.1f}],\"source\":\"{}\"}}", x0, y0, x1,
                 y1, name);
  *num_roads = n;
  return j;
}

void ViewServer::LoadMap(const std::string& osm) {
  map_json_ = RoadsJson(osm, &map_roads_);
  map_source_ = osm;
}

std::string ViewServer::Describe() const {
  std::string d = player_ ? fmt::format("log {} ({} of {} events drawn, {:.1f} s)", o_.log, player_->size(),
                                        player_->events_in_file(), (player_->end_us() - player_->start_us()) * 1e-6)
                          : fmt::format("live {}", o_.url);
  d += map_source_.empty() ? ", no map" : fmt::format(", map {} ({} roads)", map_source_, map_roads_);
  if (player_ && !player_->problems().empty()) d += "; log problem: " + player_->problems();
  return d;
}

std::string ViewServer::StatusJson() {
  if (!player_) return fmt::format("\"live\":true,\"t_us\":{},\"playing\":true,\"clients\":{}", WallNowUs(), clients_);
  return fmt::format("\"live\":false,\"t_us\":{},\"t_rel_s\":{:.3f},\"duration_s\":{:.3f},\"playing\":{},"
                     "\"speed\":{},\"clients\":{}",
                     player_->clock_us(), (player_->clock_us() - player_->start_us()) * 1e-6,
                     (player_->end_us() - player_->start_us()) * 1e-6, player_->playing(), player_->speed(), clients_);
}

std::string ViewServer::Control(const std::string& key, const std::string& value, int* status) {
  *status = 400;
  if (!player_) return *status = 409, "live view: nothing to play, pause or seek\n";
  std::lock_guard<std::mutex> lk(mu_);
  autoplay_ = false;  // the page took control
  if (key == "play") {
    if (player_->clock_us() >= player_->end_us()) player_->Seek(0, &state_);
    player_->SetPlaying(true);
  } else if (key == "pause") {
    player_->SetPlaying(false);
  } else if (key == "speed" || key == "seek") {
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    const double duration_s = (player_->end_us() - player_->start_us()) * 1e-6;
    if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(v))
      return key + "=" + value + ": expected a number\n";
    if (key == "speed") {
      if (!(v > 0 && v <= 100)) return fmt::format("speed={}: expected (0, 100]\n", value);
      player_->SetSpeed(v);
    } else {
      if (v < 0 || v > duration_s) return fmt::format("seek={}: expected 0..{:.3f} s (the log's duration)\n", value, duration_s);
      player_->Seek(v, &state_);
    }
  } else {
    return "expected one of play, pause, speed=X, seek=S\n";
  }
  *status = 200;
  dirty_ = true;
  return "{" + StatusJson() + "}";
}

void ViewServer::SetupRoutes() {
  httplib::Server& s = *http_;
  s.set_keep_alive_timeout(5);
  s.set_read_timeout(5, 0);
  s.set_payload_max_length(4096);
  s.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    size_t bytes = 0;
    for (const auto& [k, v] : req.headers) bytes += k.size() + v.size() + 4;
    if (bytes <= o_.max_header_bytes) return httplib::Server::HandlerResponse::Unhandled;
    res.status = 431;
    res.set_content(fmt::format("request headers of {} bytes: at most {} accepted\n", bytes, o_.max_header_bytes),
                    "text/plain");
    return httplib::Server::HandlerResponse::Handled;
  });
  s.set_error_handler([](const httplib::Request&, httplib::Response& res) {
    if (res.body.empty()) res.set_content(fmt::format("{}\n", res.status), "text/plain");
    Harden(res);
  });
  auto page = [](const httplib::Request&, httplib::Response& res) {
    Harden(res);
    res.set_content(IndexHtml(), "text/html; charset=utf-8");
  };
  s.Get("/", page);
  s.Get("/index.html", page);
  s.Get("/app.js", [](const httplib::Request&, httplib::Response& res) {
    Harden(res);
    res.set_content(AppJs(), "text/javascript; charset=utf-8");
  });
  s.Get("/api/map", [this](const httplib::Request&, httplib::Response& res) {
    Harden(res);
    res.set_content(map_json_, "application/json");
  });
  s.Get("/api/status", [this](const httplib::Request&, httplib::Response& res) {
    Harden(res);
    std::lock_guard<std::mutex> lk(mu_);
    const ViewCounts& c = state_.counts();
    res.set_content(fmt::format("{{{},\"pose_mcl\":{},\"particles\":{}}}", StatusJson(), c.pose_mcl, c.particles),
                    "application/json");
  });
  s.Post("/api/control", [this](const httplib::Request& req, httplib::Response& res) {
    Harden(res);
    if (req.params.size() != 1) {
      res.status = 400;
      res.set_content("expected one parameter: play, pause, speed=X or seek=S\n", "text/plain");
      return;
    }
    int status = 400;
    const std::string body = Control(req.params.begin()->first, req.params.begin()->second, &status);
    res.status = status;
    res.set_content(body, status == 200 ? "application/json" : "text/plain");
  });
  s.Get("/api/events", [this](const httplib::Request&, httplib::Response& res) {
    Harden(res);
    {
      std::lock_guard<std::mutex> lk(mu_);
      ++clients_;
      if (player_ && autoplay_) {
        autoplay_ = false;
        player_->SetPlaying(true);
      }
    }
    auto cursor = std::make_shared<TrailCursor>();
    auto last_tick = std::make_shared<int64_t>(-1);
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, cursor, last_tick](size_t, httplib::DataSink& sink) {
          std::string msg;
          {
            std::unique_lock<std::mutex> lk(mu_);
            cv_.wait_for(lk, std::chrono::seconds(1), [&] { return stopping_.load() || tick_ != *last_tick; });
            if (stopping_.load()) return false;
            if (tick_ == *last_tick) {
              msg = ": keep-alive\n\n";  // nothing new for a second (paused log, quiet bus)
            } else {
              *last_tick = tick_;
              const int64_t now = player_ ? player_->clock_us() : WallNowUs();
              msg = "data: " + state_.Frame(cursor.get(), now, StatusJson()) + "\n\n";
            }
          }
          return sink.write(msg.data(), msg.size());
        },
        [this](bool) {
          std::lock_guard<std::mutex> lk(mu_);
          --clients_;
        });
  });
}

void ViewServer::Tick() {
  const auto period = std::chrono::microseconds(static_cast<int64_t>(1e6 / o_.rate_hz));
  auto next = std::chrono::steady_clock::now();
  int64_t last_us = SteadyNowUs();
  while (!stopping_.load()) {
    next += period;  // absolute deadlines: the frame rate does not drift
    std::this_thread::sleep_until(next);
    const int64_t now_us = SteadyNowUs();
    std::lock_guard<std::mutex> lk(mu_);
    if (player_ && player_->playing()) {
      player_->Advance(now_us - last_us, &state_);
      dirty_ = true;
    }
    last_us = now_us;
    if (!dirty_) continue;  // paused log, quiet bus: the streams send keep-alives only
    dirty_ = false;
    ++tick_;
    cv_.notify_all();
  }
}

void ViewServer::LiveLoop() {
  bus_->Subscribe(std::string("(") + kViewChannelRegex + ")",
                  [this](const std::string& ch, const uint8_t* d, size_t n, int64_t t_us) {
                    std::lock_guard<std::mutex> lk(mu_);
                    dirty_ = state_.Observe(ch, d, n, t_us) || dirty_;
                  });
  while (!stopping_.load()) bus_->Handle(50);
}

int ViewServer::Bind() {
  if (o_.port == 0) {
    port_ = http_->bind_to_any_port(o_.bind);
  } else {
    port_ = http_->bind_to_port(o_.bind, o_.port) ? o_.port : -1;
  }
  if (port_ < 0)
    throw Error(fmt::format("cannot listen on {}:{} (address not local, or the port is in use: try --port 0)",
                            o_.bind, o_.port));
  return port_;
}

void ViewServer::Serve() {
  if (port_ < 0) Bind();
  serving_ = true;
  if (stopping_.load()) {
    serving_ = false;
    return;
  }
  ticker_ = std::thread([this] { Tick(); });
  if (bus_) live_ = std::thread([this] { LiveLoop(); });
  http_->listen_after_bind();
  serving_ = false;
}

void ViewServer::Stop() {
  stopping_ = true;
  cv_.notify_all();
  // httplib's stop() only acts once the listen loop runs: repeat it until Serve() has returned,
  // so a Stop() that comes while Serve() is starting is not lost.
  while (serving_.load()) {
    http_->stop();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

}  // namespace maploc::view
