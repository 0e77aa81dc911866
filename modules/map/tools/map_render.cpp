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

}  // namespace

void RegisterRender(CLI::App* map_cmd, int* exit_code) {
  auto* cmd = map_cmd->add_subcommand(
      "render", "Draw roads, features, optional trajectories and matches to a PNG\n"
                "Example: maploc map render --osm ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_00.osm "
                "--trajectory ../shared/data/kitti_gps_osm_karlsruhe/gps_per_odometry_frame/00.csv --out seq00.png");
  auto o = std::make_shared<MapOptions>();
  auto osm = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>("map.png");
  auto trajectories = std::make_shared<std::vector<std::string>>();
  auto matches = std::make_shared<std::string>();
  auto feature_csv = std::make_shared<std::string>();
  auto max_px = std::make_shared<int>(2000);
  auto distance = std::make_shared<bool>(false);
  auto crop_track = std::make_shared<bool>(false);
  cmd->add_option("--osm", *osm, "OSM extract or compiled .maploc-map")->required();
  cmd->add_option("--out", *out, "Output PNG (default map.png)");
  cmd->add_option("--trajectory", *trajectories, "GPS track (CSV lat_deg,lon_deg or KML); repeatable");
  cmd->add_option("--matches", *matches, "CSV x_m,y_m,map_x_m,map_y_m: lines from estimates to map points");
  cmd->add_option("--features", *feature_csv, "Extra features CSV (id,kind,x_m,y_m or lat_deg,lon_deg[,sxx_m2,sxy_m2,syy_m2])");
  cmd->add_option("--max-px", *max_px, "Longest image side [px] (default 2000)");
  cmd->add_flag("--distance", *distance, "Shade the distance raster in the background");
  cmd->add_flag("--crop-to-track", *crop_track, "Frame the trajectories (+100 m) instead of the whole map");
  AddMapOptions(cmd, o.get());
  cmd->callback([=] {
    const bool compiled = osm->size() > 11 && osm->substr(osm->size() - 11) == ".maploc-map";
    const Map map = compiled ? Map::LoadCache(*osm) : Map::Compile(*osm, ParamsFrom(*o));
    std::vector<std::vector<Eigen::Vector2d>> tracks;
    for (const std::string& t : *trajectories) {
      std::vector<Eigen::Vector2d> pts;
      for (const LatLon& ll : ReadTrack(t)) pts.push_back(map.projection().Forward(ll));
      tracks.push_back(pts);
    }
    const auto match_lines = matches->empty() ? decltype(ReadMatches("")){} : ReadMatches(*matches);
    Eigen::Vector2d lo = map.roads().min_map(), hi = map.roads().max_map();
    if (*crop_track && !tracks.empty()) {
      lo = hi = tracks[0][0];
      for (const auto& t : tracks)
        for (const auto& p : t) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
      lo -= Eigen::Vector2d::Constant(100.0);
      hi += Eigen::Vector2d::Constant(100.0);
    }
    const double margin = 20.0;
    lo -= Eigen::Vector2d::Constant(margin);
    hi += Eigen::Vector2d::Constant(margin);
    const double px_per_m = *max_px / std::max(hi.x() - lo.x(), hi.y() - lo.y());
    const int W = std::max(64, static_cast<int>((hi.x() - lo.x()) * px_per_m));
    const int H = std::max(64, static_cast<int>((hi.y() - lo.y()) * px_per_m));
    auto px = [&](const Eigen::Vector2d& p) {  // map (y north) -> image (row down)
      return cv::Point(static_cast<int>(std::lround((p.x() - lo.x()) * px_per_m * 16)),
                       static_cast<int>(std::lround((hi.y() - p.y()) * px_per_m * 16)));
    };
    cv::Mat img(H, W, CV_8UC3, cv::Scalar(245, 245, 245));
    if (*distance) {
      for (int r = 0; r < H; ++r)
        for (int c = 0; c < W; ++c) {
          const double x = lo.x() + (c + 0.5) / px_per_m, y = hi.y() - (r + 0.5) / px_per_m;
          const float d = std::min(map.distance().Distance(x, y), 50.0f);
          // light green near roads fading to grey at 50 m
          img.at<cv::Vec3b>(r, c) = cv::Vec3b(static_cast<uchar>(190 + d), static_cast<uchar>(235 - 0.6f * d),
                                              static_cast<uchar>(190 + d));
        }
    }
    // roads: minor classes first so the main roads stay on top
    for (int pass = 0; pass < 2; ++pass)
      for (const RoadSegment& s : map.roads().segments()) {
        const RoadWay& w = map.roads().ways()[s.way];
        const bool minor = w.highway == "service" || w.highway == "residential" || w.highway == "living_street" ||
                           w.highway == "unclassified";
        if ((pass == 0) != minor) continue;
        const int thick = std::max(1, static_cast<int>(std::lround(2.0 * w.half_width_m * px_per_m * 0.6)));
        cv::line(img, px(s.p_a), px(s.p_b), ClassColour(w.highway), thick, cv::LINE_AA, 4);
        if (w.oneway != Oneway::kNo && s.length_m * px_per_m > 12) {  // small arrow mid-segment
          const Eigen::Vector2d dir = (w.oneway == Oneway::kForward ? 1.0 : -1.0) * s.tangent;
          const Eigen::Vector2d mid = 0.5 * (s.p_a + s.p_b);
          cv::arrowedLine(img, px(mid - 3.0 / px_per_m * dir), px(mid + 3.0 / px_per_m * dir), {40, 40, 40}, 1,
                          cv::LINE_AA, 4, 0.6);
        }
      }
    std::vector<MapFeature> features = map.features().features();
    if (!feature_csv->empty())
      for (MapFeature& f : ReadFeatureCsv(*feature_csv, map.projection(), map.params().osm.feature_sigma_m))
        features.push_back(std::move(f));
    for (const MapFeature& f : features) {
      const cv::Scalar col = f.kind.find("traffic_signals") != std::string::npos ? cv::Scalar(0, 0, 200)
                             : f.kind == "natural=tree"                           ? cv::Scalar(0, 140, 0)
                                                                                 : cv::Scalar(180, 80, 0);
      cv::circle(img, px(f.p_map), 3 * 16, col, cv::FILLED, cv::LINE_AA, 4);
    }
    const cv::Scalar track_cols[] = {{230, 60, 0}, {200, 0, 200}, {0, 160, 0}, {0, 120, 255}};
    for (size_t t = 0; t < tracks.size(); ++t) {
      for (size_t i = 1; i < tracks[t].size(); ++i)
        cv::line(img, px(tracks[t][i - 1]), px(tracks[t][i]), track_cols[t % 4], 2, cv::LINE_AA, 4);
      cv::circle(img, px(tracks[t].front()), 6 * 16, track_cols[t % 4], 2, cv::LINE_AA, 4);  // start
    }
    for (const auto& [a, b] : match_lines) cv::line(img, px(a), px(b), {0, 200, 255}, 1, cv::LINE_AA, 4);
    // scale bar (100 m) and attribution; Hershey fonts have no (c) glyph, so draw the circle.
    const int bar = static_cast<int>(100.0 * px_per_m);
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
    // legend
    struct Item { const char* text; cv::Scalar col; bool dot; };
    const Item legend[] = {{"motorway/trunk", ClassColour("motorway"), false}, {"primary", ClassColour("primary"), false},
                           {"secondary", ClassColour("secondary"), false}, {"tertiary", ClassColour("tertiary"), false},
                           {"residential/other", ClassColour("residential"), false}, {"service", ClassColour("service"), false},
                           {"trajectory", track_cols[0], false}, {"traffic signals", {0, 0, 200}, true},
                           {"lamps/signs/other features", {180, 80, 0}, true}};
    cv::rectangle(img, {6, 6}, {250, 14 + 20 * static_cast<int>(sizeof legend / sizeof legend[0])}, {255, 255, 255}, cv::FILLED);
    int ly = 24;
    for (const Item& it : legend) {
      if (it.dot) cv::circle(img, {30, ly - 5}, 4, it.col, cv::FILLED, cv::LINE_AA);
      else cv::line(img, {16, ly - 5}, {44, ly - 5}, it.col, 3, cv::LINE_AA);
      cv::putText(img, it.text, {52, ly}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
      ly += 20;
    }
    if (!cv::imwrite(*out, img)) throw Error(*out + ": cannot write the PNG");
    std::printf("%s: %d x %d px, %.3f px/m, %zu segments, %zu features, %zu trajectories, %zu matches\n",
                out->c_str(), W, H, px_per_m, map.roads().segments().size(), features.size(), tracks.size(),
                match_lines.size());
    *exit_code = 0;
  });
}

}  // namespace maploc::map::cli_detail
