#include "maploc/camera/stereo_source.hpp"

#include <cstring>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "maploc/common/error.hpp"

namespace maploc::camera {

ImageSize PngSize(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open image (no such file or not readable)");
  unsigned char h[24];
  in.read(reinterpret_cast<char*>(h), sizeof(h));
  static const unsigned char kSig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (in.gcount() < 24 || std::memcmp(h, kSig, 8) != 0 || std::memcmp(h + 12, "IHDR", 4) != 0)
    throw Error(path + ": not a PNG image (bad signature or IHDR header)");
  auto be32 = [](const unsigned char* p) {
    return static_cast<int>((uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3]);
  };
  return ImageSize{be32(h + 16), be32(h + 20)};
}

ImageSize CheckSequenceImages(const kitti::Sequence& seq) {
  if (seq.size() == 0) throw Error(seq.dir + ": no frames");
  const ImageSize ref = PngSize(seq.left_images[0]);
  if (ref.width <= 0 || ref.height <= 0) throw Error(seq.left_images[0] + ": empty image");
  auto check = [&](const std::string& p) {
    const ImageSize s = PngSize(p);
    if (!(s == ref))
      throw Error(p + ": image is " + std::to_string(s.width) + "x" + std::to_string(s.height) + ", expected " +
                  std::to_string(ref.width) + "x" + std::to_string(ref.height) + " (the size of " +
                  seq.left_images[0] + ")");
  };
  for (size_t i = 0; i < seq.size(); ++i) {
    check(seq.left_images[i]);
    check(seq.right_images[i]);
  }
  return ref;
}

bool LoadGray(const std::string& path, const ImageSize& expected, std::vector<uint8_t>* pixels, std::string* why) {
  const cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (img.empty()) {
    *why = path + ": cannot decode image";
    return false;
  }
  if (img.cols != expected.width || img.rows != expected.height) {
    *why = path + ": image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) + ", expected " +
           std::to_string(expected.width) + "x" + std::to_string(expected.height);
    return false;
  }
  pixels->resize(static_cast<size_t>(img.cols) * static_cast<size_t>(img.rows));
  for (int r = 0; r < img.rows; ++r)
    std::memcpy(pixels->data() + static_cast<size_t>(r) * static_cast<size_t>(img.cols), img.ptr(r),
                static_cast<size_t>(img.cols));
  return true;
}

}  // namespace maploc::camera
