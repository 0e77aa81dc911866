// Database building and logistic fit on the bundled KITTI 06 frames (real images).
#include <catch2/catch.hpp>

#include <cmath>

#include <opencv2/imgcodecs.hpp>

#include "maploc/common/kitti.hpp"
#include "maploc/placerec/matcher.hpp"
#include "maploc/placerec/placedb.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc::placerec;

namespace {

struct Kitti {
  maploc::kitti::Sequence seq = maploc::kitti::OpenSequence(std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06");
  std::vector<TraversalFrame> frames;
  Kitti() {
    for (size_t i = 0; i < seq.poses.size(); ++i) {
      TraversalFrame t;
      t.frame = static_cast<int>(i);
      t.x = seq.poses[i](2, 3);
      t.y = -seq.poses[i](0, 3);
      frames.push_back(t);
    }
  }
  FrameLoader Loader() const {
    return [this](int f) { return std::vector<cv::Mat>{cv::imread(seq.left_images[f], cv::IMREAD_GRAYSCALE)}; };
  }
};

}  // namespace

TEST_CASE("Nodes are picked at the fixed distance spacing", "[placerec][placedb]") {
  std::vector<TraversalFrame> f;
  for (int i = 0; i < 50; ++i) f.push_back({i, 0.7 * i, 0.0, 0.0, false});
  const auto picked = SelectBySpacing(f, 2.0);
  REQUIRE(picked.size() >= 2);
  CHECK(picked[0] == 0);
  for (size_t i = 1; i < picked.size(); ++i) {
    const double gap = f[picked[i]].x - f[picked[i - 1]].x;
    CHECK(gap >= 2.0);
    CHECK(gap < 2.0 + 0.7 + 1e-9);  // the first frame past the spacing
  }
}

TEST_CASE("Place database from KITTI 06 frames: spacing, headings, labels and a real-image match", "[placerec][placedb]") {
  Kitti k;
  REQUIRE(k.frames.size() == 40);
  PlaceDbBuildParams p;
  p.spacing_m = 3.0;
  const PlaceDatabase db =
      BuildPlaceDatabase(k.frames, p, k.Loader(), [](const TraversalFrame& f) { return f.frame < 20; });
  REQUIRE(db.size() >= 5);
  for (size_t i = 1; i < db.size(); ++i) {
    CHECK(std::hypot(db.node(i).x - db.node(i - 1).x, db.node(i).y - db.node(i - 1).y) >= 3.0);
    CHECK(db.node(i).on_road == (db.node(i).source_frame < 20));
  }
  // The car drives straight ahead (KITTI z = our x) at the start of 06: heading ~ 0.
  CHECK(std::fabs(db.node(0).heading_rad) < 0.2);
  // A frame between two nodes matches a node within one spacing (real images, small viewpoint change).
  PlaceMatcher m(db, MatcherParams());
  const int frame = db.node(3).source_frame + 1;
  const cv::Mat img = cv::imread(k.seq.left_images[frame], cv::IMREAD_GRAYSCALE);
  DirdExtractor ex(db.dird());
  const auto q = ex.Compute(img);
  const MatchResult r = m.SearchGlobal(q.data());
  REQUIRE(r.node >= 0);
  CHECK(std::hypot(db.node(r.node).x - k.frames[frame].x, db.node(r.node).y - k.frames[frame].y) <= 3.0 + 1.5);
}

TEST_CASE("placedb fit gives a positive steepness and a d0 between same and different distances", "[placerec][placedb]") {
  Kitti k;
  PlaceDbBuildParams p;
  p.spacing_m = 3.0;
  PlaceDatabase db = BuildPlaceDatabase(k.frames, p, k.Loader(), nullptr);
  PlaceDbFitParams fp;
  fp.same_radius_m = 2.0;
  fp.different_radius_m = 8.0;
  const auto fits = FitPlaceDatabase(&db, k.frames, k.Loader(), fp);
  REQUIRE(fits.size() == 1);
  CHECK(fits[0].alpha > 0);
  CHECK(db.logistic()[0].d0 == fits[0].d0);
  CHECK(fits[0].positives > 0);
  CHECK(fits[0].negatives > 0);
  CHECK_THROWS(BuildPlaceDatabase(k.frames, p, [](int) { return std::vector<cv::Mat>(); }, nullptr));
}

TEST_CASE("Six-camera frames: per-camera descriptors, masks and matching", "[placerec][placedb]") {
  // Six "cameras" = six vertical strips of each KITTI frame (a stand-in for a Ladybug2 head), with
  // a mask blanking the bottom third of the last one (e.g. the car body).
  Kitti k;
  const auto six = [&](int f) {
    const cv::Mat img = cv::imread(k.seq.left_images[f], cv::IMREAD_GRAYSCALE);
    std::vector<cv::Mat> cams;
    const int w = img.cols / 6;
    for (int c = 0; c < 6; ++c) cams.push_back(img(cv::Rect(c * w, 0, w, img.rows)).clone());
    return cams;
  };
  const cv::Mat probe = six(0)[5];
  cv::Mat mask(probe.size(), CV_8UC1, cv::Scalar(255));
  mask(cv::Rect(0, 2 * probe.rows / 3, probe.cols, probe.rows - 2 * probe.rows / 3)).setTo(0);
  std::vector<cv::Mat> masks(6);
  masks[5] = mask;
  PlaceDbBuildParams p;
  p.spacing_m = 3.0;
  p.num_cameras = 6;
  const PlaceDatabase db = BuildPlaceDatabase(k.frames, p, six, nullptr, masks);
  REQUIRE(db.num_cameras() == 6);
  REQUIRE(db.size() >= 5);
  // Camera c of node k is the descriptor of strip c of its frame (camera-major layout).
  DirdExtractor ex(db.dird());
  const auto strips = six(db.node(2).source_frame);
  for (int c = 0; c < 6; ++c) {
    const auto d = ex.Compute(strips[c], masks[c]);
    CHECK(std::equal(d.begin(), d.end(), db.Descriptor(2, c)));
  }
  // A frame between nodes matches a nearby node with all six cameras summed (eq. 4).
  const int frame = db.node(3).source_frame + 1;
  std::vector<uint8_t> q;
  const auto qs = six(frame);
  for (int c = 0; c < 6; ++c) {
    const auto d = ex.Compute(qs[c], masks[c]);
    q.insert(q.end(), d.begin(), d.end());
  }
  PlaceMatcher m(db, MatcherParams());
  const MatchResult r = m.SearchGlobal(q.data());
  REQUIRE(r.node >= 0);
  CHECK(std::hypot(db.node(r.node).x - k.frames[frame].x, db.node(r.node).y - k.frames[frame].y) <= 3.0 + 1.5);
}
