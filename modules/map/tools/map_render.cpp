// `maploc map render`: roads (by class), features, optional trajectories and matches to a PNG,
// with the OSM attribution the ODbL asks for on the image.
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_common.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"

namespace maploc::map::cli_detail {
namespace {

cv::Scalar ClassColour(const std::string& h) {  // BGR
  if (h.rfind("motorway", 0) == 0 || h.rfind("trunk", 0) == 0) return {60, 60, 220};
  if (h.rfind("primary", 0) == 0) return {60, 140, 240};
  if (h.rfind("secondary", 0) == 0) return {80, 200, 240};
  if (h.rfind("tertiary", 0) == 0) return {140, 220, 220};
  if (h == "service") return {170, 170, 170};
  return {110, 110, 110};
}

// x_m,y_m,map_x_m,map_y_m rows: a line from an estimate to its matched map point.
std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> ReadMatches(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the matches CSV");
  std::string line;
  std::getline(in, line);
  if (line.find("x_m") == std::string::npos)
    throw Error(path + ": line 1: expected the header x_m,y_m,map_x_m,map_y_m");
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> out;
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    double a, b, c, d;
    if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &a, &b, &c, &d) != 4)
      throw Error(path + ": line " + std::to_string(n) + ": expected 4 numbers x_m,y_m,map_x_m,map_y_m");
    out.push_back({{a, b}, {c, d}});
  }
  return out;
}

struct RenderOptions {
  MapOptions map;
  std::string osm;
  std::string out = "map.png";
  std::vector<std::string> trajectories;
  std::string matches;
  std::string feature_csv;
  int max_px = 2000;
  bool distance = false;
  bool crop_track = false;
};

// The image and its map -> pixel transform (x east right, y north up).
struct Canvas {
  Eigen::Vector2d lo, hi;
  double px_per_m = 1.0;
  int W = 64, H = 64;
  cv::Mat img;
  cv::Point Px(const Eigen::Vector2d& p) const {  // map (y north) -> image (row down), 4 fractional bits
    return cv::Point(static_cast<int>(std::lround((p.x() - lo.x()) * px_per_m * 16)),
                     static_cast<int>(std::lround((hi.y() - p.y()) * px_per_m * 16)));
  }
};

const cv::Scalar kTrackColours[] = {{230, 60, 0}, {200, 0, 200}, {0, 160, 0}, {0, 120, 255}};

// The whole map, or the trajectories (+100 m) when cropping, plus a 20 m margin.
Canvas MakeCanvas(const Map& map, const std::vector<std::vector<Eigen::Vector2d>>& tracks, const RenderOptions& o) {
  Canvas cv_;
  Eigen::Vector2d lo = map.roads().min_map(), hi = map.roads().max_map();
  if (o.crop_track && !tracks.empty()) {
    lo = hi = tracks[0][0];
    for (const auto& t : tracks)
      for (const auto& p : t) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
    lo -= Eigen::Vector2d::Constant(100.0);
    hi += Eigen::Vector2d::Constant(100.0);
  }
  const double margin = 20.0;
  cv_.lo = lo - Eigen::Vector2d::Constant(margin);
  cv_.hi = hi + Eigen::Vector2d::Constant(margin);
  cv_.px_per_m = o.max_px / std::max(cv_.hi.x() - cv_.lo.x(), cv_.hi.y() - cv_.lo.y());
  cv_.W = std::max(64, static_cast<int>((cv_.hi.x() - cv_.lo.x()) * cv_.px_per_m));
  cv_.H = std::max(64, static_cast<int>((cv_.hi.y() - cv_.lo.y()) * cv_.px_per_m));
  cv_.img = cv::Mat(cv_.H, cv_.W, CV_8UC3, cv::Scalar(245, 245, 245));
  return cv_;
}

void DrawDistance(const Map& map, Canvas* c) {
  for (int r = 0; r < c->H; ++r)
    for (int col = 0; col < c->W; ++col) {
      const double x = c->lo.x() + (col + 0.5) / c->px_per_m, y = c->hi.y() - (r + 0.5) / c->px_per_m;
      const float d = std::min(map.distance().Distance(x, y), 50.0f);
      // light green near roads fading to grey at 50 m
      c->img.at<cv::Vec3b>(r, col) = cv::Vec3b(static_cast<uchar>(190 + d), static_cast<uchar>(235 - 0.6f * d),
                                               static_cast<uchar>(190 + d));
    }
}

void DrawRoads(const Map& map, Canvas* c) {
  const double px_per_m = c->px_per_m;
  // minor classes first so the main roads stay on top
  for (int pass = 0; pass < 2; ++pass)
    for (const RoadSegment& s : map.roads().segments()) {
      const RoadWay& w = map.roads().ways()[s.way];
      const bool minor = w.highway == "service" || w.highway == "residential" || w.highway == "living_street" ||
                         w.highway == "unclassified";
      if ((pass == 0) != minor) continue;
      const int thick = std::max(1, static_cast<int>(std::lround(2.0 * w.half_width_m * px_per_m * 0.6)));
      cv::line(c->img, c->Px(s.p_a), c->Px(s.p_b), ClassColour(w.highway), thick, cv::LINE_AA, 4);
      if (w.oneway != Oneway::kNo && s.length_m * px_per_m > 12) {  // small arrow mid-segment
        const Eigen::Vector2d dir = (w.oneway == Oneway::kForward ? 1.0 : -1.0) * s.tangent;
        const Eigen::Vector2d mid = 0.5 * (s.p_a + s.p_b);
        cv::arrowedLine(c->img, c->Px(mid - 3.0 / px_per_m * dir), c->Px(mid + 3.0 / px_per_m * dir), {40, 40, 40}, 1,
                        cv::LINE_AA, 4, 0.6);
      }
    }
}

void DrawFeatures(const std::vector<MapFeature>& features, Canvas* c) {
  for (const MapFeature& f : features) {
    const cv::Scalar col = f.kind.find("traffic_signals") != std::string::npos ? cv::Scalar(0, 0, 200)
                           : f.kind == "natural=tree"                           ? cv::Scalar(0, 140, 0)
                                                                               : cv::Scalar(180, 80, 0);
    cv::circle(c->img, c->Px(f.p_map), 3 * 16, col, cv::FILLED, cv::LINE_AA, 4);
  }
}

void DrawTracks(const std::vector<std::vector<Eigen::Vector2d>>& tracks,
                const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& match_lines, Canvas* c) {
  for (size_t t = 0; t < tracks.size(); ++t) {
    for (size_t i = 1; i < tracks[t].size(); ++i)
      cv::line(c->img, c->Px(tracks[t][i - 1]), c->Px(tracks[t][i]), kTrackColours[t % 4], 2, cv::LINE_AA, 4);
    cv::circle(c->img, c->Px(tracks[t].front()), 6 * 16, kTrackColours[t % 4], 2, cv::LINE_AA, 4);  // start
  }
  for (const auto& [a, b] : match_lines) cv::line(c->img, c->Px(a), c->Px(b), {0, 200, 255}, 1, cv::LINE_AA, 4);
}

// Scale bar (100 m) and the ODbL attribution; Hershey fonts have no (c) glyph, so draw the circle.
void DrawScaleAndAttribution(Canvas* c) {
  cv::Mat& img = c->img;
  const int W = c->W, H = c->H;
  const int bar = static_cast<int>(100.0 * c->px_per_m);
  cv::line(img, {20, H - 20}, {20 + bar, H - 20}, {0, 0, 0}, 3);
  cv::putText(img, "100 m", {20, H - 30}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  const std::string text = "OpenStreetMap contributors";
  int base = 0;
  const double fs = std::max(0.5, W / 2000.0 * 0.8);
  const cv::Size ts = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, fs, 1, &base);
  const int r = ts.height / 2 + 2;
  const cv::Point org(W - ts.width - 2 * r - 20, H - 12);
  cv::rectangle(img, {org.x - 2 * r - 8, org.y - ts.height - 8}, {W - 6, H - 4}, {255, 255, 255}, cv::FILLED);
  cv::circle(img, {org.x - r - 2, org.y - ts.height / 2}, r, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, "c", {org.x - r - 2 - r / 2 - 1, org.y - ts.height / 2 + r / 2}, cv::FONT_HERSHEY_SIMPLEX,
              fs * 0.55, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, text, {org.x + 4, org.y}, cv::FONT_HERSHEY_SIMPLEX, fs, {0, 0, 0}, 1, cv::LINE_AA);
}

void DrawLegend(cv::Mat* img) {
  struct Item { const char* text; cv::Scalar col; bool dot; };
  const Item legend[] = {{"motorway/trunk", ClassColour("motorway"), false}, {"primary", ClassColour("primary"), false},
                         {"secondary", ClassColour("secondary"), false}, {"tertiary", ClassColour("tertiary"), false},
                         {"residential/other", ClassColour("residential"), false}, {"service", ClassColour("service"), false},
                         {"trajectory", kTrackColours[0], false}, {"traffic signals", {0, 0, 200}, true},
                         {"lamps/signs/other features", {180, 80, 0}, true}};
  cv::rectangle(*img, {6, 6}, {250, 14 + 20 * static_cast<int>(sizeof legend / sizeof legend[0])}, {255, 255, 255}, cv::FILLED);
  int ly = 24;
  for (const Item& it : legend) {
    if (it.dot) cv::circle(*img, {30, ly - 5}, 4, it.col, cv::FILLED, cv::LINE_AA);
    else cv::line(*img, {16, ly - 5}, {44, ly - 5}, it.col, 3, cv::LINE_AA);
    cv::putText(*img, it.text, {52, ly}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    ly += 20;
  }
}

void RunRender(const RenderOptions& o) {
  const bool compiled = o.osm.size() > 11 && o.osm.substr(o.osm.size() - 11) == ".maploc-map";
  const Map map = compiled ? Map::LoadCache(o.osm) : Map::Compile(o.osm, ParamsFrom(o.map));
  std::vector<std::vector<Eigen::Vector2d>> tracks;
  for (const std::string& t : o.trajectories) {
    std::vector<Eigen::Vector2d> pts;
    for (const LatLon& ll : ReadTrack(t)) pts.push_back(map.projection().Forward(ll));
    tracks.push_back(pts);
  }
  const auto match_lines = o.matches.empty() ? decltype(ReadMatches("")){} : ReadMatches(o.matches);
  Canvas c = MakeCanvas(map, tracks, o);
  if (o.distance) DrawDistance(map, &c);
  DrawRoads(map, &c);
  std::vector<MapFeature> features = map.features().features();
  if (!o.feature_csv.empty())
    for (MapFeature& f : ReadFeatureCsv(o.feature_csv, map.projection(), map.params().osm.feature_sigma_m))
      features.push_back(std::move(f));
  DrawFeatures(features, &c);
  DrawTracks(tracks, match_lines, &c);
  DrawScaleAndAttribution(&c);
  DrawLegend(&c.img);
  if (!cv::imwrite(o.out, c.img)) throw Error(o.out + ": cannot write the PNG");
  std::printf("%s: %d x %d px, %.3f px/m, %zu segments, %zu features, %zu trajectories, %zu matches\n",
              o.out.c_str(), c.W, c.H, c.px_per_m, map.roads().segments().size(), features.size(), tracks.size(),
              match_lines.size());
}

}  // namespace

void RegisterRender(CLI::App* map_cmd, int* exit_code) {
  auto* cmd = map_cmd->add_subcommand(
      "render", "Draw roads, features, optional trajectories and matches to a PNG\n"
                "Example: maploc map render --osm ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_00.osm "
                "--trajectory ../shared/data/kitti_gps_osm_karlsruhe/gps_per_odometry_frame/00.csv --out seq00.png");
  auto o = std::make_shared<RenderOptions>();
  cmd->add_option("--osm", o->osm, "OSM extract or compiled .maploc-map")->required();
  cmd->add_option("--out", o->out, "Output PNG (default map.png)");
  cmd->add_option("--trajectory", o->trajectories, "GPS track (CSV lat_deg,lon_deg or KML); repeatable");
  cmd->add_option("--matches", o->matches, "CSV x_m,y_m,map_x_m,map_y_m: lines from estimates to map points");
  cmd->add_option("--features", o->feature_csv, "Extra features CSV (id,kind,x_m,y_m or lat_deg,lon_deg[,sxx_m2,sxy_m2,syy_m2])");
  cmd->add_option("--max-px", o->max_px, "Longest image side [px] (default 2000)");
  cmd->add_flag("--distance", o->distance, "Shade the distance raster in the background");
  cmd->add_flag("--crop-to-track", o->crop_track, "Frame the trajectories (+100 m) instead of the whole map");
  AddMapOptions(cmd, &o->map);
  cmd->callback([o, exit_code] {
    RunRender(*o);
    *exit_code = 0;
  });
}

}  // namespace maploc::map::cli_detail
