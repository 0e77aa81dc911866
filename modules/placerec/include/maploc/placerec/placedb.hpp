#pragma once
// Building a place database from a traversal (paper A §2.1 "Database Creation": nodes at fixed
// distance intervals, each with the vehicle position and the visual features) and fitting the
// per-camera logistic of eq. (3) on a labelled traversal. No files here: images come through a
// callback, so the same code serves folders, logs and tests.
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "maploc/placerec/database.hpp"
#include "maploc/placerec/logistic_fit.hpp"

namespace maploc::placerec {

struct TraversalFrame {
  int frame = 0;             // frame index in the traversal
  double x = 0, y = 0;       // position in the map frame [m] (GNSS / ground truth)
  double heading_rad = 0;    // [rad], used when has_heading
  bool has_heading = false;  // otherwise taken from the direction of travel
};

/// Images of one frame, one per camera (CV_8UC1 or CV_8UC3).
using FrameLoader = std::function<std::vector<cv::Mat>(int frame)>;
/// On-road label of a node position (a label file, a constant, or "within D m of a road").
using OnRoadLabel = std::function<bool(const TraversalFrame&)>;

struct PlaceDbBuildParams {
  double spacing_m = 2.0;  // distance between consecutive nodes [m]
  int num_cameras = 1;     // images per frame [-]
  DirdParams dird;
  CompactCodeParams codes;  // fitted on the built nodes (databases of >= 2 nodes)
  bool Validate(std::string* error) const;

  template <typename A>
  void Serialize(A* a) {
    a->Visit("spacing_m", &spacing_m, "m", "distance between consecutive nodes", params::NonNegative());
    a->Visit("num_cameras", &num_cameras, "-", "images per frame", params::Between(1, 64));
    a->VisitStruct("dird", &dird, "the descriptor");
    a->VisitStruct("codes", &codes, "compact codes of the coarse global search");
  }
};

/// Indices into frames: the first frame, then each frame at least spacing_m from the last pick.
std::vector<size_t> SelectBySpacing(const std::vector<TraversalFrame>& frames, double spacing_m);

/// masks: empty, or one mask per camera (empty Mat = none). Throws maploc::Error on a loader
/// returning the wrong number of images.
PlaceDatabase BuildPlaceDatabase(const std::vector<TraversalFrame>& frames, const PlaceDbBuildParams& params,
                                 const FrameLoader& load, const OnRoadLabel& on_road,
                                 const std::vector<cv::Mat>& masks = {});

struct PlaceDbFitParams {
  double same_radius_m = 5.0;        // same place: node within this distance of the frame [m]
  double different_radius_m = 15.0;  // different place: farther than this; pairs in between unused [m]
  int frame_stride = 1;              // use every n-th traversal frame [-]
  LogisticFitParams fit;
  bool Validate(std::string* error) const;

  template <typename A>
  void Serialize(A* a) {
    a->Visit("same_radius_m", &same_radius_m, "m", "same place: node within this distance of the frame",
             params::Positive());
    a->Visit("different_radius_m", &different_radius_m, "m", "different place: farther than this",
             params::Positive());
    a->Visit("frame_stride", &frame_stride, "-", "use every n-th traversal frame", params::AtLeast(1));
    a->VisitStruct("fit", &fit, "the logistic fit of eq. (3)");
  }
};

/// Fits (d0, alpha) per camera on a labelled traversal and stores them in db. Returns the fits.
std::vector<LogisticFit> FitPlaceDatabase(PlaceDatabase* db, const std::vector<TraversalFrame>& traversal,
                                          const FrameLoader& load, const PlaceDbFitParams& params,
                                          const std::vector<cv::Mat>& masks = {});

}  // namespace maploc::placerec
