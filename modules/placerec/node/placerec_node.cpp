// Node adapter of the place recogniser: decodes the panoramic frame's camera images in place
// (raw GRAY8 / BGR8 views, no copy), extracts DIRD per camera, runs the windowed / global matcher
// and publishes the best node. Configure loads the database (may throw); Step never throws.
#include "placerec_node.hpp"

#include <memory>

#include <opencv2/imgcodecs.hpp>

#include "maploc/common/error.hpp"
#include "maploc/pano_frame_t.hpp"
#include "maploc/place_match_t.hpp"
#include "maploc/placerec/dird.hpp"
#include "maploc/placerec/matcher.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/stereo_frame_t.hpp"

namespace maploc::placerec {
namespace {

using namespace maploc::runtime;

// What the node subscribes: the panoramic head's frames (every camera), or the left image of a
// stereo pair as a one-camera frame (a stereo car without a panoramic head).
enum class InputType { kPano, kStereoLeft };

struct NodeParams {
  std::string database;               // place database file (maploc placedb build)
  InputType input_type = InputType::kPano;
  std::string input = "CAMERA_PANO";  // pano_frame_t (stereo_frame_t with input_type stereo_left)
  std::string output = "PLACE_MATCH"; // place_match_t
  MatcherParams matcher;              // its keys sit directly in the module's section

  template <typename A>
  void Serialize(A* a) {
    a->Visit("database", &database, "-", "place database file (maploc placedb build)");
    a->VisitEnum("input_type", &input_type,
                 params::Choices<InputType>{{"pano", InputType::kPano}, {"stereo_left", InputType::kStereoLeft}},
                 "pano: pano_frame_t, all cameras; stereo_left: stereo_frame_t, its left image (1-camera database)");
    a->Visit("input", &input, "-", "pano_frame_t channel (stereo_frame_t with input_type stereo_left)");
    a->Visit("output", &output, "-", "place_match_t channel");
    matcher.Serialize(a);
  }
};

class PlacerecModule : public Module {
 public:
  void Configure(const ConfigNode& cfg) override {
    ReadParams(cfg, &p_);
    std::string why;
    if (!p_.matcher.Validate(&why)) throw Error(cfg.Where(why.substr(8, why.find(' ') - 8)) + ": " + why);
    if (p_.database.empty()) throw Error(cfg.Where("database") + ": a place database file is required");
    db_ = std::make_unique<PlaceDatabase>(PlaceDatabase::Load(p_.database));
    if (db_->size() == 0) throw Error(cfg.Where("database") + ": " + p_.database + " has no nodes");
    matcher_ = std::make_unique<PlaceMatcher>(*db_, p_.matcher);
    extractor_ = std::make_unique<DirdExtractor>(db_->dird());
    query_.assign(static_cast<size_t>(db_->num_cameras()) * db_->descriptor_bytes(), 0);
    if (p_.input_type == InputType::kStereoLeft && db_->num_cameras() != 1)
      throw Error(cfg.Where("input_type") + ": stereo_left gives one camera per frame, but " + p_.database + " has " +
                  std::to_string(db_->num_cameras()) + " (build it from the left images: placedb build --log LOG "
                  "--image-channel CAMERA_STEREO)");
  }

  void Connect(Ports& ports) override {
    if (p_.input_type == InputType::kPano)
      frames_ = ports.AddInput<pano_frame_t>(p_.input, InputPolicy::Latest());
    else
      stereo_ = ports.AddInput<stereo_frame_t>(p_.input, InputPolicy::Latest());
    out_ = ports.AddOutput<place_match_t>(p_.output);
    bad_frames_ = ports.AddCounter("bad_frames");
    unconfident_ = ports.AddCounter("unconfident");
    global_ = ports.AddCounter("global_searches");
    compressed_ = ports.AddCounter("compressed_images");
    log_ = &ports.log();
    ports.SetEventDriven();
    // Preallocate the output's top list.
    out_->msg().top_node_ids.reserve(static_cast<size_t>(p_.matcher.num_top));
    out_->msg().top_probabilities.reserve(static_cast<size_t>(p_.matcher.num_top));
  }

  StepStatus Step(const StepContext& ctx) noexcept override {
    int64_t utime = 0;
    bool described = false;
    if (frames_ != nullptr) {
      if (!frames_->Take()) return StepStatus::kIdle;
      utime = frames_->msg().utime;
      described = Describe(frames_->msg(), ctx);
    } else {
      if (!stereo_->Take()) return StepStatus::kIdle;
      utime = stereo_->msg().utime;
      described = DescribeCamera(stereo_->msg().left, 0, ctx);
    }
    if (!described) {
      ++*bad_frames_;
      return StepStatus::kError;
    }
    const MatchResult r = matcher_->Match(query_.data());
    place_match_t& m = out_->msg();
    m.utime = utime;  // capture time of the query frame
    m.simulated = false;
    m.confident = r.confident;
    m.node_id = r.confident ? r.node : -1;
    const PlaceNode* n = r.node >= 0 ? &db_->node(static_cast<size_t>(r.node)) : nullptr;
    m.x = n ? n->x : 0.0;
    m.y = n ? n->y : 0.0;
    m.heading_rad = n ? n->heading_rad : 0.0;
    m.on_road = n ? n->on_road : false;
    m.probability = static_cast<float>(r.probability);
    m.confidence = static_cast<float>(r.confidence);
    m.search = r.global ? place_match_t::SEARCH_GLOBAL : place_match_t::SEARCH_WINDOW;
    m.num_compared = r.num_compared;
    m.num_top = static_cast<int32_t>(r.top.size());
    m.top_node_ids.resize(r.top.size());
    m.top_probabilities.resize(r.top.size());
    for (size_t i = 0; i < r.top.size(); ++i) {
      m.top_node_ids[i] = r.top[i].node;
      m.top_probabilities[i] = static_cast<float>(r.top[i].probability);
    }
    out_->Publish();
    if (r.global) ++*global_;
    if (!r.confident) {
      ++*unconfident_;
      return StepStatus::kDegraded;
    }
    return StepStatus::kOk;
  }

 private:
  // Views the frame's images (raw formats without copying) and fills query_. False on a frame
  // that does not fit the database (camera count, size, format): counted, never thrown.
  bool Describe(const pano_frame_t& f, const StepContext& ctx) noexcept {
    if (f.num_cameras != db_->num_cameras() || static_cast<int>(f.cameras.size()) != db_->num_cameras()) {
      log_->Warn(ctx.now_us, "frame with %g cameras, the database has %g", double(f.num_cameras),
                 double(db_->num_cameras()));
      return false;
    }
    for (int c = 0; c < db_->num_cameras(); ++c)
      if (!DescribeCamera(f.cameras[static_cast<size_t>(c)], c, ctx)) return false;
    return true;
  }

  // Camera c's DIRD into its slot of query_; false (logged) on an image that cannot be viewed.
  bool DescribeCamera(const image_t& im, int c, const StepContext& ctx) noexcept {
    const size_t B = static_cast<size_t>(db_->descriptor_bytes());
    try {
      cv::Mat view;
      if (im.pixel_format == image_t::FORMAT_GRAY8 || im.pixel_format == image_t::FORMAT_BGR8) {
        const int channels = im.pixel_format == image_t::FORMAT_GRAY8 ? 1 : 3;
        if (im.width <= 0 || im.height <= 0 || im.stride < im.width * channels ||
            static_cast<int64_t>(im.stride) * im.height > static_cast<int64_t>(im.data.size())) {
          log_->Warn(ctx.now_us, "camera %g: image size does not match its data", double(c));
          return false;
        }
        view = cv::Mat(im.height, im.width, channels == 1 ? CV_8UC1 : CV_8UC3, const_cast<uint8_t*>(im.data.data()),
                       static_cast<size_t>(im.stride));
      } else if (im.pixel_format == image_t::FORMAT_PNG || im.pixel_format == image_t::FORMAT_JPEG) {
        ++*compressed_;  // decoding allocates: fine for logs, not the live path
        view = cv::imdecode(im.data, cv::IMREAD_GRAYSCALE);
        if (view.empty()) return false;
      } else {
        log_->Warn(ctx.now_us, "camera %g: unsupported pixel format %g", double(c), double(im.pixel_format));
        return false;
      }
      extractor_->Compute(view, cv::Mat(), query_.data() + static_cast<size_t>(c) * B);
    } catch (...) {  // cv::Exception / maploc::Error on a malformed image: a bad frame, not a crash
      return false;
    }
    return true;
  }

  NodeParams p_;
  std::unique_ptr<PlaceDatabase> db_;
  std::unique_ptr<PlaceMatcher> matcher_;
  std::unique_ptr<DirdExtractor> extractor_;
  std::vector<uint8_t> query_;
  Input<pano_frame_t>* frames_ = nullptr;
  Input<stereo_frame_t>* stereo_ = nullptr;
  Output<place_match_t>* out_ = nullptr;
  int64_t *bad_frames_ = nullptr, *unconfident_ = nullptr, *global_ = nullptr, *compressed_ = nullptr;
  RtLog* log_ = nullptr;
};

}  // namespace

void RegisterPlacerecNode() {
  RegisterModule("placerec", "place recognition: CAMERA_PANO (or the left image of CAMERA_STEREO) -> PLACE_MATCH (DIRD, windowed/global search)",
                 [] { return std::make_unique<PlacerecModule>(); });
}

}  // namespace maploc::placerec
