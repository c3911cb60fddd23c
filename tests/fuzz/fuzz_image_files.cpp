// Fuzz target: the files armeye reads besides scan.yaml: 16-bit depth PNGs, 8-bit images,
// uint16 label PNGs, binary PLY clouds and handle JSON. The first byte picks the reader, the
// rest is the file. Beyond not crashing: refusals are one line, and what is accepted has the
// type the reader promises (depth CV_32F in metres, no negative depth; gray or BGR 8-bit;
// labels CV_16U; a PLY's attribute arrays as long as its points).
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <opencv2/core.hpp>

#include "armeye/io/image_io.hpp"
#include "armeye/io/json.hpp"
#include "armeye/io/ply.hpp"
#include "fuzz_support.hpp"

namespace {

void Check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_image_files: %s\n", what);
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace armeye;
  if (size == 0) return 0;
  const int reader = data[0] % 5;
  const char* names[] = {"depth.png", "image.png", "labels.png", "cloud.ply", "handle.json"};
  const std::filesystem::path file = fuzz::ScratchDir() / names[reader];
  fuzz::WriteBytes(file, data + 1, size - 1);
  fuzz::ExpectOneLineErrors(names[reader], [&] {
    switch (reader) {
      case 0: {
        const cv::Mat depth_m = ReadDepthPng(file, 0.0001);
        Check(depth_m.type() == CV_32FC1, "depth is not CV_32F");
        double lo = 0.0;
        cv::minMaxIdx(depth_m, &lo, nullptr, nullptr, nullptr, depth_m == depth_m);
        Check(!(lo < 0.0), "negative depth");
        break;
      }
      case 1: {
        const cv::Mat image = ReadImage8(file);
        Check(image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3),
              "an image is not 8-bit gray or BGR");
        break;
      }
      case 2:
        Check(ReadLabelsPng(file).type() == CV_16UC1, "labels are not CV_16U");
        break;
      case 3: {
        const PointCloud cloud = ReadPly(file);
        Check(cloud.IsConsistent(), "an accepted cloud breaks its own contract");
        break;
      }
      default:
        (void)ReadHandleJson(file);
        break;
    }
  });
  return 0;
}
