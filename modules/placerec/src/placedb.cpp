#include "maploc/placerec/placedb.hpp"

#include <cmath>

#include "maploc/common/error.hpp"
#include "maploc/placerec/l1.hpp"

namespace maploc::placerec {

bool PlaceDbBuildParams::Validate(std::string* error) const {
  if (!(spacing_m >= 0)) {
    if (error) *error = "placedb.spacing_m must be >= 0 m";
    return false;
  }
  if (num_cameras < 1 || num_cameras > 64) {
    if (error) *error = "placedb.num_cameras must be 1..64";
    return false;
  }
  return dird.Validate(error) && codes.Validate(error);
}

bool PlaceDbFitParams::Validate(std::string* error) const {
  if (!(same_radius_m > 0) || !(different_radius_m >= same_radius_m) || frame_stride < 1) {
    if (error) *error = "placedb fit: need 0 < same_radius_m <= different_radius_m and frame_stride >= 1";
    return false;
  }
  return true;
}

std::vector<size_t> SelectBySpacing(const std::vector<TraversalFrame>& frames, double spacing_m) {
  std::vector<size_t> picked;
  for (size_t i = 0; i < frames.size(); ++i) {
    if (!picked.empty()) {
      const TraversalFrame& last = frames[picked.back()];
      if (std::hypot(frames[i].x - last.x, frames[i].y - last.y) < spacing_m) continue;
    }
    picked.push_back(i);
  }
  return picked;
}

namespace {

std::vector<cv::Mat> LoadChecked(const FrameLoader& load, int frame, int cameras) {
  std::vector<cv::Mat> images = load(frame);
  if (static_cast<int>(images.size()) != cameras)
    throw Error("placedb: frame " + std::to_string(frame) + " has " + std::to_string(images.size()) +
                " camera images, expected " + std::to_string(cameras));
  return images;
}

void Describe(DirdExtractor* ex, const std::vector<cv::Mat>& images, const std::vector<cv::Mat>& masks,
              std::vector<uint8_t>* out) {
  const size_t B = static_cast<size_t>(ex->descriptor_bytes());
  out->resize(images.size() * B);
  for (size_t c = 0; c < images.size(); ++c)
    ex->Compute(images[c], c < masks.size() ? masks[c] : cv::Mat(), out->data() + c * B);
}

// Direction of travel at frame i: towards the next frame at least 0.5 m away (else the previous).
double TravelHeading(const std::vector<TraversalFrame>& f, size_t i) {
  for (size_t j = i + 1; j < f.size(); ++j)
    if (std::hypot(f[j].x - f[i].x, f[j].y - f[i].y) > 0.5) return std::atan2(f[j].y - f[i].y, f[j].x - f[i].x);
  for (size_t j = i; j-- > 0;)
    if (std::hypot(f[i].x - f[j].x, f[i].y - f[j].y) > 0.5) return std::atan2(f[i].y - f[j].y, f[i].x - f[j].x);
  return 0.0;
}

}  // namespace

PlaceDatabase BuildPlaceDatabase(const std::vector<TraversalFrame>& frames, const PlaceDbBuildParams& params,
                                 const FrameLoader& load, const OnRoadLabel& on_road,
                                 const std::vector<cv::Mat>& masks) {
  std::string err;
  if (!params.Validate(&err)) throw Error(err);
  if (frames.empty()) throw Error("placedb build: the traversal has no frames");
  PlaceDatabase db(params.num_cameras, params.dird);
  DirdExtractor ex(params.dird);
  std::vector<uint8_t> d;
  for (size_t i : SelectBySpacing(frames, params.spacing_m)) {
    const TraversalFrame& f = frames[i];
    Describe(&ex, LoadChecked(load, f.frame, params.num_cameras), masks, &d);
    PlaceNode n;
    n.id = static_cast<int32_t>(db.size());
    n.source_frame = f.frame;
    n.x = f.x;
    n.y = f.y;
    n.heading_rad = f.has_heading ? f.heading_rad : TravelHeading(frames, i);
    n.on_road = on_road ? on_road(f) : true;
    db.Add(n, d.data());
  }
  if (db.size() >= 2) db.BuildCodes(params.codes);  // fitted on this (reference) traversal only
  return db;
}

std::vector<LogisticFit> FitPlaceDatabase(PlaceDatabase* db, const std::vector<TraversalFrame>& traversal,
                                          const FrameLoader& load, const PlaceDbFitParams& params,
                                          const std::vector<cv::Mat>& masks) {
  std::string err;
  if (!params.Validate(&err)) throw Error(err);
  if (db->size() == 0) throw Error("placedb fit: the database has no nodes");
  const int C = db->num_cameras();
  const size_t B = static_cast<size_t>(db->descriptor_bytes());
  DirdExtractor ex(db->dird());
  std::vector<std::vector<double>> dist(static_cast<size_t>(C));
  std::vector<int> label;
  std::vector<uint8_t> q;
  for (size_t t = 0; t < traversal.size(); t += static_cast<size_t>(params.frame_stride)) {
    const TraversalFrame& f = traversal[t];
    Describe(&ex, LoadChecked(load, f.frame, C), masks, &q);
    for (size_t k = 0; k < db->size(); ++k) {
      const double r = std::hypot(db->node(k).x - f.x, db->node(k).y - f.y);
      if (r > params.same_radius_m && r <= params.different_radius_m) continue;  // ambiguous band
      label.push_back(r <= params.same_radius_m ? 1 : 0);
      for (int c = 0; c < C; ++c) dist[c].push_back(L1Distance(q.data() + c * B, db->Descriptor(k, c), B));
    }
  }
  std::vector<LogisticFit> fits;
  for (int c = 0; c < C; ++c) {
    LogisticFit fit;
    try {
      fit = FitLogistic(dist[c], label, params.fit);
    } catch (const Error& e) {
      throw Error("placedb fit, camera " + std::to_string(c) + ": " + e.what() +
                  " (are the traversal positions in the database's map frame?)");
    }
    if (!(fit.alpha > 0))
      throw Error("placedb fit, camera " + std::to_string(c) + ": fitted alpha = " + std::to_string(fit.alpha) +
                  " (distances do not decrease for the same place); refusing to store it");
    db->logistic()[c].d0 = fit.d0;
    db->logistic()[c].alpha = fit.alpha;
    fits.push_back(fit);
  }
  return fits;
}

}  // namespace maploc::placerec
