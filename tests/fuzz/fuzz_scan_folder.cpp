// Fuzz target: scan.yaml of an armeye-scan/1 folder (../shared/SCAN_FORMAT.md). The folder holds
// small valid images, depth, labels and a handle file the YAML may name (frame_0.png,
// frame_1.png, gt/depth.png, gt/labels.png, gt/handle.json); the YAML itself is the input.
// Beyond not crashing: a refusal is a ScanError with one line, and an accepted scan is
// consistent (reference in range, every image of the camera's size, rigid poses).
#include <cstdio>
#include <cstdlib>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "armeye/io/scan_io.hpp"
#include "fuzz_support.hpp"

namespace {

const std::filesystem::path& Folder() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d = armeye::fuzz::ScratchDir() / "scan";
    std::filesystem::create_directories(d / "gt");
    cv::Mat image(6, 8, CV_8UC1);
    cv::randu(image, 0, 255);
    cv::imwrite((d / "frame_0.png").string(), image);
    cv::imwrite((d / "frame_1.png").string(), image);
    cv::imwrite((d / "gt/depth.png").string(), cv::Mat(6, 8, CV_16UC1, cv::Scalar(5000)));
    cv::imwrite((d / "gt/labels.png").string(), cv::Mat(6, 8, CV_16UC1, cv::Scalar(1)));
    std::FILE* f = std::fopen((d / "gt/handle.json").string().c_str(), "w");
    std::fputs(R"({"found": true, "center_base_m": [0, 0, 1], "size_m": [0.1, 0.02, 0.03],)"
               R"( "axes_base": [[1, 0, 0], [0, 0, 1], [0, -1, 0]]})",
               f);
    std::fclose(f);
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace armeye;
  armeye::fuzz::WriteBytes(Folder() / "scan.yaml", data, size);
  try {
    const Scan scan = ReadScan(Folder());
    std::string why;
    if (!scan.IsValid(&why)) {
      std::fprintf(stderr, "ReadScan accepted a scan that breaks the contract: %s\n", why.c_str());
      std::abort();
    }
  } catch (const ScanError& e) {
    armeye::fuzz::RequireOneLine("ReadScan", e.what());
  }
  return 0;
}
