// Images on disk: 16-bit depth PNGs in a scan's unit, 8-bit images, label maps, and a
// colour-mapped depth image for people to look at. Every reader throws std::runtime_error with
// one line naming the file and the problem.
#pragma once

#include <filesystem>

#include <opencv2/core.hpp>

namespace armeye {

/// A uint16 depth PNG -> CV_32F metres (value * unit_m), 0 -> NaN.
cv::Mat ReadDepthPng(const std::filesystem::path& path, double unit_m);

/// CV_32F metres -> uint16 PNG in unit_m; NaN, <= 0 and values beyond 65535 units -> 0.
void WriteDepthPng(const std::filesystem::path& path, const cv::Mat& depth_m, double unit_m);

/// A per-pixel confidence in [0, 1] (CV_32F) -> 8-bit PNG, 255 = 1 (as `armeye reconstruct`
/// writes confidence.png).
void WriteConfidencePng(const std::filesystem::path& path, const cv::Mat& confidence);

/// The inverse of WriteConfidencePng: a single-channel 8-bit PNG -> CV_32F in [0, 1].
cv::Mat ReadConfidencePng(const std::filesystem::path& path);

/// CV_32F metres -> CV_16U in unit_m with the same rules as WriteDepthPng.
cv::Mat DepthToU16(const cv::Mat& depth_m, double unit_m);

/// An 8-bit gray or colour image (alpha dropped; 16-bit refused).
cv::Mat ReadImage8(const std::filesystem::path& path);

/// A uint16 label PNG (8-bit is widened).
cv::Mat ReadLabelsPng(const std::filesystem::path& path);

/// Writes any image cv::imwrite can; throws naming the file when it cannot.
void WriteImage(const std::filesystem::path& path, const cv::Mat& image);

/// Turbo colour map of a depth map (near = red, far = blue), unknown pixels black. The range is
/// the 2nd to 98th percentile of the valid depths unless min_m < max_m are given.
cv::Mat ColorizeDepth(const cv::Mat& depth_m, double min_m = 0.0, double max_m = 0.0);

}  // namespace armeye
