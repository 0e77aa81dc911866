// `maploc view`: the live map view in the browser.
#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>

#include "maploc/common/error.hpp"
#include "maploc/runtime/bus.hpp"
#include "maploc/runtime/cli.hpp"
#include "maploc/runtime/runtime.hpp"
#include "view_server.hpp"

namespace maploc::tools {

namespace {
int RunView(view::ViewOptions o) {
  if (o.log.empty() && o.url.empty()) o.url = runtime::kDefaultLiveUrl;
  view::ViewServer server(o);
  const int port = server.Bind();
  std::printf("maploc view: %s\nmaploc view: serving http://%s:%d/  (Ctrl-C stops)\n", server.Describe().c_str(),
              o.bind.c_str(), port);
  std::fflush(stdout);
  std::atomic<bool>& stop = runtime::InstallStopSignals();
  std::thread watcher([&] {
    while (!stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    server.Stop();
  });
  server.Serve();
  stop.store(true);
  watcher.join();
  return 0;
}
}  // namespace

void RegisterView(cli::Cli& cli) {
  auto o = std::make_shared<view::ViewOptions>();
  CLI::App* c = cli.root->add_subcommand(
      "view",
      "Map view in the browser: OSM roads, particle cloud, POSE_MCL with its covariance ellipse, POSE_SMOOTHED, "
      "GROUND_TRUTH, PLACE_MATCH, landmarks, MAP_UPDATE features and their trails, and module health from "
      "STATS_*. Live from the bus (a separate process: it cannot delay the filter) or from a recorded run with "
      "play / pause / speed / seek. Listens on 127.0.0.1 only unless --bind says otherwise; from a laptop: "
      "ssh -L 8080:localhost:8080 robot.\n"
      "Example: maploc view --log out/run07.lcm      (then open http://127.0.0.1:8080/)\n"
      "Example: maploc view --url udpm://239.255.76.67:7667?ttl=0 --map ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_07.osm");
  auto* url = c->add_option("--url", o->url, "LCM URL to view live (default: the live bus)");
  c->add_option("--log", o->log, "LCM log of a `maploc run` to play instead")->excludes(url);
  c->add_option("--map", o->map_osm,
                "OSM extract of the filter's map (default with --log: the run's CONFIG modules.mcl.osm)");
  c->add_option("--port", o->port, "TCP port (0 = any free port, printed)")->capture_default_str();
  c->add_option("--bind", o->bind, "address to listen on (0.0.0.0 exposes the view to the network)")
      ->capture_default_str();
  c->add_option("--rate", o->rate_hz, "frames per second sent to each page [Hz]")->capture_default_str();
  c->add_option("--speed", o->speed, "log: initial replay speed [x]")->capture_default_str();
  c->add_option("--max-particles", o->params.max_particles, "particles drawn per frame")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  c->callback([o, &cli] { cli.exit_code = RunView(*o); });
}

}  // namespace maploc::tools
