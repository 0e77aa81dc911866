// Steady-state allocation check of the stereo VO (DESIGN §4: Step does not allocate): after a
// few warm-up frames of a size, StereoOdometry::Process on real KITTI frames must not call
// operator new, nor malloc / calloc / realloc / posix_memalign / aligned_alloc / memalign
// directly (cv::Mat buffers come from posix_memalign, Eigen's dynamic matrices from malloc).
// Counted as the runtime's allocation test counts: replacements in this executable only.
#include <catch2/catch.hpp>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <new>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "maploc/common/build_paths.hpp"
#include "maploc/common/kitti.hpp"
#include "maploc/vo/stereo_odometry.hpp"

extern "C" {
void* __libc_malloc(size_t);  // NOLINT: glibc's own entry points, which the replacements call
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void __libc_free(void*);
}

namespace {
std::atomic<long> g_news{0}, g_mallocs{0};
std::atomic<bool> g_counting{false};
void CountMalloc() {
  if (g_counting.load(std::memory_order_relaxed)) g_mallocs.fetch_add(1);
}
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_news.fetch_add(1);
  if (void* p = __libc_malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { __libc_free(p); }  // pairs with the __libc_malloc above
void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }

extern "C" {
void* malloc(size_t n) {
  CountMalloc();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t size) {
  CountMalloc();
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t n) {
  CountMalloc();
  return __libc_realloc(p, n);
}
void* memalign(size_t alignment, size_t n) {
  CountMalloc();
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(size_t alignment, size_t n) {
  CountMalloc();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, size_t alignment, size_t n) {
  CountMalloc();
  void* p = __libc_memalign(alignment, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}

namespace {
using namespace maploc;
using namespace maploc::vo;

struct Frames {
  CameraModel camera;
  std::vector<cv::Mat> left, right;
};

/// The bundled KITTI 06 frames, optionally resized (the camera model with them).
Frames LoadFrames(cv::Size size = cv::Size()) {
  const auto seq = kitti::OpenSequence(std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06");
  Frames f;
  f.camera = CameraModelFromKitti(seq.dir + "/calib.txt");
  cv::Size native;
  for (size_t i = 0; i < seq.size(); ++i) {
    cv::Mat l = cv::imread(seq.left_images[i], cv::IMREAD_GRAYSCALE);
    cv::Mat r = cv::imread(seq.right_images[i], cv::IMREAD_GRAYSCALE);
    native = l.size();
    if (!size.empty()) {
      cv::resize(cv::Mat(l), l, size, 0, 0, cv::INTER_LINEAR);
      cv::resize(cv::Mat(r), r, size, 0, 0, cv::INTER_LINEAR);
    }
    f.left.push_back(l);
    f.right.push_back(r);
  }
  if (!size.empty()) {
    f.camera.width = native.width;
    f.camera.height = native.height;
    f.camera = f.camera.Resized(size.width, size.height);
  }
  return f;
}

struct Count {
  long news = 0, mallocs = 0;
  int frames = 0, lost = 0, min_inliers = 1 << 30;
};

/// Runs the VO over all frames; counts from frame `warmup` on.
Count RunCounted(const Frames& f, const StereoParams& params, size_t warmup) {
  StereoOdometry vo(f.camera, params);
  Count c;
  // No Catch macros inside the counted loop: they may allocate themselves.
  for (size_t i = 0; i < f.left.size(); ++i) {
    if (i == warmup) {
      g_news = 0;
      g_mallocs = 0;
      g_counting = true;
    }
    const Motion m = vo.Process(f.left[i], f.right[i], static_cast<int64_t>(i) * 100000);
    if (i >= warmup) {
      ++c.frames;
      if (m.status == Status::kLost) ++c.lost;
      c.min_inliers = std::min(c.min_inliers, m.inliers);
    }
  }
  g_counting = false;
  c.news = g_news.load();
  c.mallocs = g_mallocs.load();
  return c;
}
}  // namespace

TEST_CASE("the counters see OpenCV, Eigen and operator new allocations", "[vo][alloc]") {
  g_news = 0;
  g_mallocs = 0;
  g_counting = true;
  {
    cv::Mat image(64, 64, CV_8UC1);           // cv::fastMalloc: posix_memalign
    Eigen::MatrixXd dynamic(16, 16);          // Eigen's aligned malloc
    std::vector<int> v(16);                   // operator new
    image.setTo(1);
    dynamic.setZero();
    v[0] = image.at<uint8_t>(0, 0) + static_cast<int>(dynamic(0, 0));
  }
  g_counting = false;
  CHECK(g_mallocs.load() >= 2);
  CHECK(g_news.load() >= 1);
}

TEST_CASE("stereo VO does not allocate per frame in steady state (KITTI 06, native size)", "[vo][alloc]") {
  const Frames f = LoadFrames();
  REQUIRE(f.left.size() >= 20);
  // The first frame sizes the buffers, the second the tracking ones; 3 frames of margin.
  const Count c = RunCounted(f, StereoParams{}, 3);
  INFO("operator new " << c.news << ", malloc family " << c.mallocs << " over " << c.frames << " frames");
  CHECK(c.frames == static_cast<int>(f.left.size()) - 3);
  CHECK(c.lost == 0);  // a real steady state: every frame tracked and estimated
  CHECK(c.min_inliers >= StereoParams{}.degraded_inliers);
  CHECK(c.news == 0);
  CHECK(c.mallocs == 0);
}

TEST_CASE("stereo VO does not allocate per frame at 1280x1024 nor with half-resolution detection", "[vo][alloc]") {
  const Frames f = LoadFrames(cv::Size(1280, 1024));
  for (bool half : {false, true}) {
    StereoParams p;
    p.detect_half_resolution = half;
    p.fusion_frames = half ? 3 : 1;  // the fusion path as well
    const Count c = RunCounted(f, p, 3);
    INFO("half " << half << ": operator new " << c.news << ", malloc family " << c.mallocs);
    CHECK(c.lost == 0);
    CHECK(c.news == 0);
    CHECK(c.mallocs == 0);
  }
}
