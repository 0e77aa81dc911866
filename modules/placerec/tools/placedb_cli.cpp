// `maploc placedb build|info|fit`: the files side of the place database (traversal folders,
// position and label CSVs); the work is in placedb.cpp.
#include <cmath>
#include <cstdlib>
#include <memory>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <fstream>
#include <map>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "bench_util.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/kitti.hpp"
#include "maploc/gnss_fix_t.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/map/map.hpp"
#include "maploc/pano_frame_t.hpp"
#include "maploc/placerec/placedb.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/stereo_frame_t.hpp"

namespace fs = std::filesystem;

namespace maploc::placerec {
namespace {

struct SourceOptions {
  std::string images_dir, poses_csv, kitti_dir, log;
  std::string image_channel = "CAMERA_PANO", gt_channel = "GROUND_TRUTH";
  std::string positions = "gt", gnss_channel = "GNSS";  // --log: node positions from GROUND_TRUTH or GNSS
  std::function<Eigen::Vector2d(double lat_deg, double lon_deg)> project;  // GNSS -> map frame (the --osm map's)
  int cameras = 1;
  std::vector<std::string> masks;
};

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    while (!tok.empty() && (tok.back() == '\r' || tok.back() == ' ')) tok.pop_back();
    out.push_back(tok);
  }
  return out;
}

double ParseNumber(const std::string& s, const std::string& file, int line, const std::string& field) {
  try {
    size_t used = 0;
    const double v = std::stod(s, &used);
    if (used != s.size() || !std::isfinite(v)) throw std::invalid_argument(s);
    return v;
  } catch (...) {
    throw Error(file + ":" + std::to_string(line) + ": field '" + field + "' = '" + s + "' is not a finite number");
  }
}

// CSV with a header naming at least frame, x, y (heading_rad optional, other columns ignored).
std::vector<TraversalFrame> ReadPosesCsv(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Error("positions " + path + ": cannot open (missing file?)");
  std::string line;
  if (!std::getline(f, line)) throw Error("positions " + path + ": empty file, expected a header `frame,x,y[,heading_rad]`");
  const auto header = SplitCsv(line);
  std::map<std::string, size_t> col;
  for (size_t i = 0; i < header.size(); ++i) col[header[i]] = i;
  for (const char* need : {"frame", "x", "y"})
    if (!col.count(need))
      throw Error("positions " + path + ":1: header lacks column '" + need + "' (expected `frame,x,y[,heading_rad]`)");
  const bool has_heading = col.count("heading_rad") > 0;
  std::vector<TraversalFrame> frames;
  int n = 1;
  while (std::getline(f, line)) {
    ++n;
    if (line.empty()) continue;
    const auto v = SplitCsv(line);
    if (v.size() < header.size())
      throw Error("positions " + path + ":" + std::to_string(n) + ": " + std::to_string(v.size()) + " fields, expected " +
                  std::to_string(header.size()));
    TraversalFrame t;
    t.frame = static_cast<int>(ParseNumber(v[col["frame"]], path, n, "frame"));
    t.x = ParseNumber(v[col["x"]], path, n, "x");
    t.y = ParseNumber(v[col["y"]], path, n, "y");
    if (has_heading) {
      t.heading_rad = ParseNumber(v[col["heading_rad"]], path, n, "heading_rad");
      t.has_heading = true;
    }
    frames.push_back(t);
  }
  if (frames.empty()) throw Error("positions " + path + ": no rows after the header");
  return frames;
}

// `frame,on_road` (0/1).
std::map<int, bool> ReadLabelsCsv(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Error("labels " + path + ": cannot open (missing file?)");
  std::map<int, bool> labels;
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    ++n;
    if (line.empty() || (n == 1 && line.find("frame") != std::string::npos)) continue;
    const auto v = SplitCsv(line);
    if (v.size() < 2) throw Error("labels " + path + ":" + std::to_string(n) + ": expected `frame,on_road`");
    const double on = ParseNumber(v[1], path, n, "on_road");
    if (on != 0 && on != 1) throw Error("labels " + path + ":" + std::to_string(n) + ": on_road must be 0 or 1");
    labels[static_cast<int>(ParseNumber(v[0], path, n, "frame"))] = on == 1;
  }
  return labels;
}

struct Source {
  std::vector<TraversalFrame> frames;
  FrameLoader load;
  std::vector<cv::Mat> masks;
  int cameras = 1;
};

cv::Mat ImageToMat(const image_t& im, const std::string& where) {
  if (im.pixel_format == image_t::FORMAT_PNG || im.pixel_format == image_t::FORMAT_JPEG) {
    cv::Mat m = cv::imdecode(im.data, cv::IMREAD_GRAYSCALE);
    if (m.empty()) throw Error(where + ": PNG/JPEG image cannot be decoded");
    return m;
  }
  const int ch = im.pixel_format == image_t::FORMAT_GRAY8 ? 1 : im.pixel_format == image_t::FORMAT_BGR8 ? 3 : 0;
  if (ch == 0) throw Error(where + ": unsupported pixel_format " + std::to_string(im.pixel_format));
  if (im.width <= 0 || im.height <= 0 || im.stride < im.width * ch ||
      static_cast<int64_t>(im.stride) * im.height > static_cast<int64_t>(im.data.size()))
    throw Error(where + ": width/height/stride do not match the " + std::to_string(im.data.size()) + " data bytes");
  return cv::Mat(im.height, im.width, ch == 1 ? CV_8UC1 : CV_8UC3, const_cast<uint8_t*>(im.data.data()),
                 static_cast<size_t>(im.stride)).clone();
}

// Camera images of one log event: pano_frame_t (all cameras) or stereo_frame_t (left camera).
bool DecodeImages(const runtime::LogEvent& ev, std::vector<cv::Mat>* images, int64_t* utime, const std::string& where) {
  pano_frame_t pano;
  if (pano.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) >= 0) {
    *utime = pano.utime;
    if (images)
      for (size_t c = 0; c < pano.cameras.size(); ++c)
        images->push_back(ImageToMat(pano.cameras[c], where + " camera " + std::to_string(c)));
    return true;
  }
  stereo_frame_t st;
  if (st.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) >= 0) {
    *utime = st.utime;
    if (images) images->push_back(ImageToMat(st.left, where + " left"));
    return true;
  }
  return false;
}

// An LCM log: image frames on image_channel, positions from ground_truth_t on gt_channel (the
// map pose when has_map_pose, else the KITTI pose projected as in --kitti), paired by utime.
// A usable GNSS fix of the log, projected into the map frame.
bool GnssPosition(const runtime::LogEvent& ev, const SourceOptions& o, TraversalFrame* t, int64_t* utime) {
  gnss_fix_t g{};
  if (g.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) < 0) return false;
  if (g.fix_type == gnss_fix_t::FIX_NONE || !std::isfinite(g.latitude_deg) || !std::isfinite(g.longitude_deg)) return false;
  const Eigen::Vector2d p = o.project(g.latitude_deg, g.longitude_deg);
  t->x = p.x(), t->y = p.y();
  *utime = g.utime;
  return true;
}

// A ground_truth_t of the log: its map pose when it has one, else the KITTI pose projected as in --kitti.
bool GtPosition(const runtime::LogEvent& ev, TraversalFrame* t, int64_t* utime) {
  ground_truth_t g{};
  if (g.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) < 0) return false;
  if (g.has_map_pose) {
    t->x = g.x, t->y = g.y, t->heading_rad = g.heading_rad, t->has_heading = true;
  } else {
    t->x = g.t_world_cam[11], t->y = -g.t_world_cam[3];
  }
  *utime = g.utime;
  return true;
}

void OpenLog(const SourceOptions& o, Source* s) {
  runtime::LogReader r(o.log);
  runtime::LogEvent ev;
  std::map<int64_t, TraversalFrame> gt;
  std::vector<int64_t> image_utimes;
  const bool from_gnss = o.positions == "gnss";
  if (from_gnss && !o.project) throw Error("--positions gnss needs --osm (the map whose projection places the fixes)");
  while (r.Next(&ev)) {
    if (from_gnss && ev.channel == o.gnss_channel) {
      TraversalFrame t;
      int64_t utime = 0;
      if (GnssPosition(ev, o, &t, &utime)) gt[utime] = t;
    } else if (!from_gnss && ev.channel == o.gt_channel) {
      TraversalFrame t;
      int64_t utime = 0;
      if (GtPosition(ev, &t, &utime)) gt[utime] = t;
    } else if (ev.channel == o.image_channel) {
      int64_t utime = 0;
      if (!DecodeImages(ev, nullptr, &utime, o.log)) continue;
      image_utimes.push_back(utime);
    }
  }
  if (image_utimes.empty())
    throw Error("log " + o.log + ": no pano_frame_t / stereo_frame_t on channel " + o.image_channel);
  if (gt.empty())
    throw Error("log " + o.log + ": no " + (from_gnss ? "gnss_fix_t on channel " + o.gnss_channel
                                                      : "ground_truth_t on channel " + o.gt_channel) +
                " for the positions");
  for (size_t k = 0; k < image_utimes.size(); ++k) {
    auto it = gt.lower_bound(image_utimes[k] - 50000);  // same capture, within 50 ms
    if (it == gt.end() || std::llabs(it->first - image_utimes[k]) > 50000) continue;
    TraversalFrame t = it->second;
    t.frame = static_cast<int>(k);
    s->frames.push_back(t);
  }
  if (s->frames.empty())
    throw Error("log " + o.log + ": no image frame has a " + (from_gnss ? "GNSS fix" : "ground-truth pose") +
                " within 50 ms");
  // Forward-only loader: frames are requested in increasing order.
  auto reader = std::make_shared<runtime::LogReader>(o.log);
  auto next = std::make_shared<int>(0);
  const std::string channel = o.image_channel, path = o.log;
  s->load = [reader, next, channel, path](int frame) {
    if (frame < *next) {
      reader->Rewind();
      *next = 0;
    }
    runtime::LogEvent e;
    while (reader->Next(&e)) {
      if (e.channel != channel) continue;
      std::vector<cv::Mat> images;
      int64_t utime = 0;
      if (!DecodeImages(e, &images, &utime, path)) continue;
      if ((*next)++ == frame) return images;
    }
    throw Error("log " + path + ": image frame " + std::to_string(frame) + " not found on a second read");
  };
}

Source OpenSource(const SourceOptions& o) {
  Source s;
  s.cameras = o.cameras;
  if (!o.log.empty()) {
    OpenLog(o, &s);
  } else if (!o.kitti_dir.empty()) {
    // KITTI odometry folder: left camera, ground-truth poses; planar map frame x = forward (z),
    // y = left (-x) of the first camera.
    const kitti::Sequence seq = kitti::OpenSequence(o.kitti_dir);
    if (seq.poses.empty()) throw Error("KITTI folder " + o.kitti_dir + " has no poses.txt for the node positions");
    if (o.cameras != 1) throw Error("--kitti gives one camera per frame; drop --cameras");
    for (size_t i = 0; i < seq.poses.size() && i < seq.size(); ++i) {
      TraversalFrame t;
      t.frame = static_cast<int>(i);
      t.x = seq.poses[i](2, 3);
      t.y = -seq.poses[i](0, 3);
      s.frames.push_back(t);
    }
    const auto files = seq.left_images;
    s.load = [files](int frame) { return std::vector<cv::Mat>{ReadImage(files.at(static_cast<size_t>(frame)), true)}; };
  } else {
    if (o.images_dir.empty() || o.poses_csv.empty())
      throw Error("give --kitti DIR, --log FILE, or --images DIR with --poses CSV");
    s.frames = ReadPosesCsv(o.poses_csv);
    std::vector<std::vector<std::string>> files;
    if (o.cameras == 1) {
      files.push_back(ListImages(o.images_dir));
    } else {
      for (int c = 0; c < o.cameras; ++c) files.push_back(ListImages(o.images_dir + "/cam" + std::to_string(c)));
      for (int c = 1; c < o.cameras; ++c)
        if (files[c].size() != files[0].size())
          throw Error("camera folders of " + o.images_dir + " differ: cam0 has " + std::to_string(files[0].size()) +
                      " images, cam" + std::to_string(c) + " has " + std::to_string(files[c].size()));
    }
    for (const auto& t : s.frames)
      if (t.frame < 0 || static_cast<size_t>(t.frame) >= files[0].size())
        throw Error("positions " + o.poses_csv + ": frame " + std::to_string(t.frame) + " has no image (" +
                    std::to_string(files[0].size()) + " images, frame = index in name order)");
    s.load = [files](int frame) {
      std::vector<cv::Mat> images;
      for (const auto& cam : files) images.push_back(ReadImage(cam[static_cast<size_t>(frame)]));
      return images;
    };
  }
  if (!o.masks.empty() && static_cast<int>(o.masks.size()) != o.cameras)
    throw Error("--mask given " + std::to_string(o.masks.size()) + " times, expected once per camera (" +
                std::to_string(o.cameras) + ")");
  for (const auto& m : o.masks) s.masks.push_back(ReadImage(m, true));
  return s;
}

void AddSourceOptions(CLI::App* app, SourceOptions* o) {
  app->add_option("--images", o->images_dir, "frames: images sorted by name (frame = index), or cam0..camN-1 subfolders");
  app->add_option("--poses", o->poses_csv, "positions CSV with header `frame,x,y[,heading_rad]` [m, rad]");
  app->add_option("--kitti", o->kitti_dir, "a KITTI odometry folder instead (image_0 + poses.txt)");
  app->add_option("--log", o->log, "an LCM log instead: images (pano_frame_t or stereo_frame_t) + ground_truth_t");
  app->add_option("--image-channel", o->image_channel, "log channel of the images")->capture_default_str();
  app->add_option("--gt-channel", o->gt_channel, "log channel of the ground_truth_t positions")->capture_default_str();
  app->add_option("--positions", o->positions,
                  "--log: node positions from gt (ground_truth_t: its map pose, else the KITTI pose as in --kitti) or "
                  "gnss (gnss_fix_t projected into the --osm map's frame: the frame mcl works in)")
      ->capture_default_str();
  app->add_option("--gnss-channel", o->gnss_channel, "log channel of the gnss_fix_t positions")->capture_default_str();
  app->add_option("--cameras", o->cameras, "images per frame")->capture_default_str();
  app->add_option("--mask", o->masks, "per-camera mask image (non-zero = usable), once per camera");
}

void PrintInfo(const PlaceDatabase& db, const std::string& path) {
  std::printf("place database %s\n", path.c_str());
  std::printf("  version %u, %zu nodes, %d camera(s), %d bytes per descriptor, DIRD %s %dx%d eps %.3g\n",
              db.file_version(), db.size(), db.num_cameras(), db.descriptor_bytes(),
              db.dird().mode == DirdMode::kCompat ? "compat" : "improved", db.dird().work_width, db.dird().work_height,
              db.dird().norm_eps);
  if (db.has_codes())
    std::printf("  compact codes: %d dims x %d camera(s) = %d bytes per node, PCA of %d reference nodes, step %.3g\n",
                db.codes().dims(), db.num_cameras(), db.codes().code_bytes(), db.codes().fit_samples(),
                db.codes().step());
  else
    std::printf("  compact codes: none (the global search scans every descriptor; add them with "
                "maploc placedb codes %s)\n", path.c_str());
  for (int c = 0; c < db.num_cameras(); ++c)
    std::printf("  camera %d: d0 = %.1f, alpha = %.4g, weight = %.2f\n", c, db.logistic()[c].d0,
                db.logistic()[c].alpha, db.logistic()[c].weight);
  if (db.size() > 0) {
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300, len = 0;
    size_t on = 0;
    for (size_t k = 0; k < db.size(); ++k) {
      const auto& n = db.node(k);
      x0 = std::min(x0, n.x), x1 = std::max(x1, n.x), y0 = std::min(y0, n.y), y1 = std::max(y1, n.y);
      if (k > 0) len += std::hypot(n.x - db.node(k - 1).x, n.y - db.node(k - 1).y);
      on += n.on_road ? 1 : 0;
    }
    std::printf("  extent x %.1f..%.1f m, y %.1f..%.1f m; path %.1f m (mean spacing %.2f m); on-road %zu of %zu\n", x0,
                x1, y0, y1, len, db.size() > 1 ? len / (db.size() - 1) : 0.0, on, db.size());
    std::printf("  frames %d..%d\n", db.node(0).source_frame, db.node(db.size() - 1).source_frame);
  }
}

struct BuildOpts {
  SourceOptions src;
  std::string out, labels_csv, mode = "improved";
  std::string osm, gps_csv;     // on-road label from the map: GNSS fix within road_distance_m
  double road_distance_m = 5.0;  // of a drivable centre-line [m]
  double spacing_m = 2.0;
  int on_road = 1;
};

// The on-road label of the nodes: from the map (positions in its frame, or GNSS rows), a labels
// CSV, or a constant.
OnRoadLabel MakeLabel(const BuildOpts& b, const std::shared_ptr<const map::Map>& map) {
  OnRoadLabel label;
  if (map && b.src.positions == "gnss" && b.gps_csv.empty() && b.labels_csv.empty()) {
    // Positions are already in the map frame: the label is the node's distance to a road.
    if (!(b.road_distance_m > 0)) throw Error("--road-distance must be positive, got " + std::to_string(b.road_distance_m));
    const double d_max = b.road_distance_m;
    label = [map, d_max](const TraversalFrame& f) {
      return map->roads().NearestSegment(Eigen::Vector2d(f.x, f.y)).distance_m <= d_max;
    };
  } else if (!b.osm.empty()) {
    if (!b.labels_csv.empty()) throw Error("--osm and --labels are alternatives: give one");
    if (b.gps_csv.empty()) throw Error("--osm needs --gps (the traversal's GNSS fixes, to place frames on the map)");
    if (!(b.road_distance_m > 0)) throw Error("--road-distance must be positive, got " + std::to_string(b.road_distance_m));
    // The map is projected around its own origin; GNSS fixes go through the same projection, so
    // the label does not depend on the frame the traversal's positions are given in.
    std::map<int, Eigen::Vector2d> fixes;
    for (const auto& r : kitti::ReadGpsCsv(b.gps_csv)) fixes[r.frame] = map->projection().Forward({r.lat_deg, r.lon_deg});
    const std::string file = b.gps_csv;
    const double d_max = b.road_distance_m;
    label = [map, fixes, file, d_max](const TraversalFrame& f) {
      const auto it = fixes.find(f.frame);
      if (it == fixes.end()) throw Error("gps " + file + ": no fix for frame " + std::to_string(f.frame));
      return map->roads().NearestSegment(it->second).distance_m <= d_max;
    };
  } else if (!b.labels_csv.empty()) {
    const auto labels = ReadLabelsCsv(b.labels_csv);
    const std::string file = b.labels_csv;
    label = [labels, file](const TraversalFrame& f) {
      const auto it = labels.find(f.frame);
      if (it == labels.end()) throw Error("labels " + file + ": no row for frame " + std::to_string(f.frame));
      return it->second;
    };
  } else {
    if (b.on_road != 0 && b.on_road != 1) throw Error("--on-road must be 0 or 1");
    const bool on = b.on_road == 1;
    label = [on](const TraversalFrame&) { return on; };
  }
  return label;
}

}  // namespace

void RegisterPlacedbCli(cli::Cli& cli) {
  CLI::App* top = cli.root->add_subcommand(
      "placedb", "Place-recognition database: build, info, codes, fit.\nExample: maploc placedb info /tmp/kitti06.pdb");
  top->require_subcommand(1);

  auto b = std::make_shared<BuildOpts>();
  CLI::App* build = top->add_subcommand(
      "build",
      "Build a database from a traversal at a fixed distance spacing.\n"
      "Example: maploc placedb build --kitti data/kitti_06 --spacing 2 --out /tmp/kitti06.pdb");
  AddSourceOptions(build, &b->src);
  build->add_option("--out", b->out, "database file to write")->required();
  build->add_option("--spacing", b->spacing_m, "node spacing [m]")->capture_default_str();
  build->add_option("--labels", b->labels_csv, "on-road labels CSV `frame,on_road` (0/1)");
  build->add_option("--on-road", b->on_road, "constant on-road label when no --labels (0/1)")->capture_default_str();
  build->add_option("--osm", b->osm, "the map: on-road label (a node within --road-distance of a drivable road; with --gps for frames given in another frame) and the projection of --positions gnss");
  build->add_option("--gps", b->gps_csv, "GNSS CSV `frame,raw_frame,lat_deg,lon_deg,alt_m` for --osm labels");
  build->add_option("--road-distance", b->road_distance_m, "on-road threshold to the nearest drivable centre-line [m]")->capture_default_str();
  build->add_option("--mode", b->mode, "DIRD mode: improved | compat")->capture_default_str();
  build->callback([b, &cli] {
    PlaceDbBuildParams p;
    p.spacing_m = b->spacing_m;
    p.num_cameras = b->src.cameras;
    if (b->mode == "compat") p.dird.mode = DirdMode::kCompat;
    else if (b->mode != "improved") throw Error("--mode must be improved or compat, got '" + b->mode + "'");
    if (b->src.positions != "gt" && b->src.positions != "gnss")
      throw Error("--positions must be gt or gnss, got '" + b->src.positions + "'");
    std::shared_ptr<const map::Map> map;
    if (!b->osm.empty()) map = std::make_shared<const map::Map>(map::Map::Compile(b->osm, map::MapParams{}));
    if (b->src.positions == "gnss") {
      if (b->src.log.empty()) throw Error("--positions gnss reads the GNSS fixes of a --log");
      if (!map) throw Error("--positions gnss needs --osm (the map whose projection places the fixes)");
      b->src.project = [map](double lat, double lon) { return map->projection().Forward({lat, lon}); };
    }
    const Source s = OpenSource(b->src);
    const OnRoadLabel label = MakeLabel(*b, map);
    const PlaceDatabase db = BuildPlaceDatabase(s.frames, p, s.load, label, s.masks);
    db.Save(b->out);
    PrintInfo(db, b->out);
    cli.exit_code = 0;
  });

  auto info_path = std::make_shared<std::string>();
  CLI::App* info = top->add_subcommand("info", "Print a database's header and node summary.\n"
                                               "Example: maploc placedb info /tmp/kitti06.pdb");
  info->add_option("file", *info_path, "database file")->required();
  info->callback([info_path, &cli] {
    PrintInfo(PlaceDatabase::Load(*info_path), *info_path);
    cli.exit_code = 0;
  });

  struct CodesOpts {
    std::string db, out;
    CompactCodeParams p;
  };
  auto co = std::make_shared<CodesOpts>();
  CLI::App* codes = top->add_subcommand(
      "codes",
      "Fit the compact codes of the coarse global search on the database's own descriptors (also for a\n"
      "version-1 file, which has none) and write the database in the current format.\n"
      "Example: maploc placedb codes /tmp/kitti06.pdb --dims 64");
  codes->add_option("file", co->db, "database file")->required();
  codes->add_option("--out", co->out, "write the database here (default: overwrite the file)");
  codes->add_option("--dims", co->p.dims, "PCA projections per camera (rounded up to 16)")->capture_default_str();
  codes->add_option("--fit-samples", co->p.max_fit_samples, "nodes the PCA is fitted on")->capture_default_str();
  codes->callback([co, &cli] {
    PlaceDatabase db = PlaceDatabase::Load(co->db);
    db.BuildCodes(co->p);
    const std::string out = co->out.empty() ? co->db : co->out;
    db.Save(out);
    PrintInfo(PlaceDatabase::Load(out), out);
    cli.exit_code = 0;
  });

  struct FitOpts {
    SourceOptions src;
    std::string db, out, osm;
    PlaceDbFitParams p;
  };
  auto f = std::make_shared<FitOpts>();
  CLI::App* fit = top->add_subcommand(
      "fit",
      "Fit the per-camera logistic (d0, alpha) of eq. (3) on a labelled traversal (positions in the map frame).\n"
      "Example: maploc placedb fit --db /tmp/kitti06.pdb --kitti data/kitti_06 --same-radius 3 --different-radius 10");
  AddSourceOptions(fit, &f->src);
  fit->add_option("--db", f->db, "database file")->required();
  fit->add_option("--out", f->out, "write the updated database here (default: overwrite --db)");
  fit->add_option("--same-radius", f->p.same_radius_m, "same place within [m]")->capture_default_str();
  fit->add_option("--different-radius", f->p.different_radius_m, "different place beyond [m]")->capture_default_str();
  fit->add_option("--stride", f->p.frame_stride, "use every n-th frame")->capture_default_str();
  fit->add_option("--osm", f->osm, "the map whose projection places the fixes of --positions gnss");
  fit->callback([f, &cli] {
    PlaceDatabase db = PlaceDatabase::Load(f->db);
    SourceOptions src = f->src;
    src.cameras = db.num_cameras();
    if (!f->osm.empty()) {
      auto map = std::make_shared<const map::Map>(map::Map::Compile(f->osm, map::MapParams{}));
      src.project = [map](double lat, double lon) { return map->projection().Forward({lat, lon}); };
    }
    const Source s = OpenSource(src);
    const auto fits = FitPlaceDatabase(&db, s.frames, s.load, f->p, s.masks);
    for (size_t c = 0; c < fits.size(); ++c)
      std::printf("camera %zu: d0 = %.1f, alpha = %.4g (%zu same / %zu different pairs, %d iterations%s)\n", c,
                  fits[c].d0, fits[c].alpha, fits[c].positives, fits[c].negatives, fits[c].iterations,
                  fits[c].converged ? "" : ", NOT converged");
    const std::string out = f->out.empty() ? f->db : f->out;
    db.Save(out);
    std::printf("wrote %s\n", out.c_str());
    cli.exit_code = 0;
  });
}

}  // namespace maploc::placerec
