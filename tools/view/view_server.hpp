#pragma once
// `maploc view`'s server: cpp-httplib (Debian libcpp-httplib-dev) serving the page and its script
// from the binary, the map's roads once, and a server-sent-event stream of ViewState frames at a
// fixed rate. The data come from the bus (live, a separate process: the view can never delay a
// module's thread) or from a log played in log time with play / pause / speed / seek.
//
// Only these paths exist: GET /, /index.html, /app.js, /api/map, /api/events, /api/status and
// POST /api/control. Anything else is 404; nothing is read from disk per request. Request headers
// over max_header_bytes in total get 431, lines over 8 KiB 400 or 414 (httplib's limits).
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "view_state.hpp"

namespace httplib {
class Server;
}
namespace maploc::runtime {
class Bus;
}

namespace maploc::view {

struct ViewOptions {
  std::string url;                // live: LCM URL ("" with log = log mode)
  std::string log;                // log mode: LCM log of a run
  std::string map_osm;            // OSM extract of the filter's map ("": the log's CONFIG modules.mcl.osm)
  std::string bind = "127.0.0.1"; // address to listen on
  int port = 8080;                // 0 = any free port
  double rate_hz = 10.0;          // frames per second to each page [Hz]
  double speed = 1.0;             // log replay speed [x]
  size_t max_header_bytes = 16384;  // total request header size accepted [bytes]
  ViewParams params;
};

/// The drivable roads of an OSM extract in the filter's map frame (the projection map::Map::Compile
/// uses with default parameters), as JSON {"roads":[[x0,y0,x1,y1,...],...],"bbox":[...],"source":..}
/// with one polyline per way at 0.1 m. Throws maploc::Error naming the file.
std::string RoadsJson(const std::string& osm, size_t* num_roads);

/// A log's drawn channels in memory, played in log time.
class LogPlayer {
 public:
  struct Event {
    int64_t t_us;
    std::string channel;
    std::vector<uint8_t> data;
  };
  /// Reads the log (throws maploc::Error naming the file); keeps only the view's channels.
  explicit LogPlayer(const std::string& path);
  /// Advances the log clock by `real_dt_us` x speed when playing and feeds the events up to it.
  void Advance(int64_t real_dt_us, ViewState* state);
  /// Log time `t_rel_s` after the first event: the state is rebuilt from the start up to it.
  void Seek(double t_rel_s, ViewState* state);
  void SetPlaying(bool playing) { playing_ = playing && next_ < events_.size(); }
  void SetSpeed(double speed) { speed_ = speed; }

  bool playing() const { return playing_; }
  double speed() const { return speed_; }
  int64_t clock_us() const { return clock_us_; }
  int64_t start_us() const { return start_us_; }
  int64_t end_us() const { return end_us_; }
  size_t size() const { return events_.size(); }
  const std::vector<Event>& events() const { return events_; }
  int64_t events_in_file() const { return events_in_file_; }
  const std::string& problems() const { return problems_; }

 private:
  void FeedUpTo(int64_t t_us, ViewState* state);
  std::vector<Event> events_;
  size_t next_ = 0;
  int64_t start_us_ = 0, end_us_ = 0, clock_us_ = 0, events_in_file_ = 0;
  bool playing_ = false;
  double speed_ = 1.0;
  std::string problems_;
};

class ViewServer {
 public:
  /// Opens the log or the bus and loads the map; throws maploc::Error naming what is wrong.
  explicit ViewServer(const ViewOptions& options);
  ~ViewServer();
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  /// Binds the socket; returns the port (throws maploc::Error when it cannot bind).
  int Bind();
  /// Serves until Stop() (from another thread or a signal watcher).
  void Serve();
  /// Ends Serve() (waits until it returns when it is running); safe from any thread but Serve()'s.
  void Stop();
  /// One line: what is viewed (log / URL, events, duration, map roads).
  std::string Describe() const;

 private:
  void SetupRoutes();
  void Tick();           // the frame clock: advances the log, wakes the event streams
  void LiveLoop();       // live: the bus thread
  std::string StatusJson();  // player state as JSON members (call with mu_ held)
  std::string Control(const std::string& key, const std::string& value, int* status);
  void LoadMap(const std::string& osm);

  ViewOptions o_;
  std::unique_ptr<httplib::Server> http_;
  std::unique_ptr<LogPlayer> player_;
  std::unique_ptr<runtime::Bus> bus_;
  std::string map_json_ = "{\"roads\":[],\"source\":\"\"}";
  size_t map_roads_ = 0;
  std::string map_source_;

  std::mutex mu_;  // guards state_, player_, tick_, clients_
  std::condition_variable cv_;
  ViewState state_;
  int64_t tick_ = 0;
  bool dirty_ = true;     // something changed since the last frame
  int clients_ = 0;
  bool autoplay_ = true;  // a log starts playing when the first page connects
  std::atomic<bool> stopping_{false};
  std::atomic<bool> serving_{false};  // Serve() is between its start and the end of listening
  std::thread ticker_, live_;
  int port_ = -1;
};

}  // namespace maploc::view
