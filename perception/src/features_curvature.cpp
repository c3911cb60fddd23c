#include <array>
#include <cmath>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <opencv2/core/utility.hpp>

#include "armeye/perception/features.hpp"

namespace armeye {

// Eqs. 3.26-3.29 with the neighbourhood = the valid points of a (2r+1)^2 image window, summed
// in O(1) per pixel from integral images of 1, x, y, z and the six second moments. Coordinates
// are taken relative to the image's mean point so the double sums do not cancel.
cv::Mat ComputeCurvature(const cv::Mat& depth_m, const PinholeCamera& camera,
                         const FeatureOptions& options, cv::Mat* valid_mask, cv::Mat* normals,
                         const cv::Mat& mask) {
  if (depth_m.empty() || depth_m.type() != CV_32F) {
    throw std::invalid_argument("curvature: depth must be CV_32F metres");
  }
  if (depth_m.cols != camera.width || depth_m.rows != camera.height) {
    throw std::invalid_argument("curvature: depth size differs from the camera");
  }
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(error);
  if (!mask.empty() && (mask.size() != depth_m.size() || mask.type() != CV_8U)) {
    throw std::invalid_argument("curvature: mask must be CV_8U of the depth's size");
  }
  const cv::Mat P = DepthToPointsCamera(depth_m, camera);
  const int w = P.cols, h = P.rows, r = options.curvature_half_window_px;
  // Reference point: mean of valid points.
  Eigen::Vector3d ref = Eigen::Vector3d::Zero();
  std::size_t nref = 0;
  for (int y = 0; y < h; y += 4) {
    for (int x = 0; x < w; x += 4) {
      const cv::Vec3f p = P.at<cv::Vec3f>(y, x);
      if (std::isfinite(p[2])) {
        ref += Eigen::Vector3d(p[0], p[1], p[2]);
        ++nref;
      }
    }
  }
  if (nref) ref /= static_cast<double>(nref);
  using Sums = std::array<double, 10>;  // n, x, y, z, xx, xy, xz, yy, yz, zz
  const int W = w + 1;
  std::vector<Sums> I(static_cast<std::size_t>(W) * (h + 1), Sums{});
  for (int y = 0; y < h; ++y) {
    Sums row{};
    const cv::Vec3f* p = P.ptr<cv::Vec3f>(y);
    for (int x = 0; x < w; ++x) {
      if (std::isfinite(p[x][2])) {
        const double a = p[x][0] - ref.x(), b = p[x][1] - ref.y(), c = p[x][2] - ref.z();
        row[0] += 1;
        row[1] += a;
        row[2] += b;
        row[3] += c;
        row[4] += a * a;
        row[5] += a * b;
        row[6] += a * c;
        row[7] += b * b;
        row[8] += b * c;
        row[9] += c * c;
      }
      const Sums& up = I[static_cast<std::size_t>(y) * W + x + 1];
      Sums& o = I[static_cast<std::size_t>(y + 1) * W + x + 1];
      for (int k = 0; k < 10; ++k) o[k] = up[k] + row[k];
    }
  }
  cv::Mat kappa(h, w, CV_32F, cv::Scalar(0));
  cv::Mat valid(h, w, CV_8U, cv::Scalar(0));
  if (normals) normals->create(h, w, CV_32FC3);
  // Rows in parallel: every pixel reads the integral image and writes only its own outputs.
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const int y0 = std::max(0, y - r), y1 = std::min(h, y + r + 1);
      const cv::Vec3f* p = P.ptr<cv::Vec3f>(y);
      float* kp = kappa.ptr<float>(y);
      std::uint8_t* vp = valid.ptr<std::uint8_t>(y);
      cv::Vec3f* np = normals ? normals->ptr<cv::Vec3f>(y) : nullptr;
      const std::uint8_t* mp = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(y);
      for (int x = 0; x < w; ++x) {
        if (np) np[x] = cv::Vec3f(0, 0, 0);
        if (!std::isfinite(p[x][2]) || (mp && !mp[x])) continue;
        const int x0 = std::max(0, x - r), x1 = std::min(w, x + r + 1);
        const Sums& A = I[static_cast<std::size_t>(y1) * W + x1];
        const Sums& B = I[static_cast<std::size_t>(y0) * W + x1];
        const Sums& C = I[static_cast<std::size_t>(y1) * W + x0];
        const Sums& D = I[static_cast<std::size_t>(y0) * W + x0];
        Sums s;
        for (int k = 0; k < 10; ++k) s[k] = A[k] - B[k] - C[k] + D[k];
        const double n = s[0];
        if (n < options.curvature_min_points) continue;
        const Eigen::Vector3d m(s[1] / n, s[2] / n, s[3] / n);  // centroid, eq. 3.27
        Eigen::Matrix3d M;                                      // eq. 3.26
        M << s[4] / n - m.x() * m.x(), s[5] / n - m.x() * m.y(), s[6] / n - m.x() * m.z(), 0,
            s[7] / n - m.y() * m.y(), s[8] / n - m.y() * m.z(), 0, 0, s[9] / n - m.z() * m.z();
        M(1, 0) = M(0, 1);
        M(2, 0) = M(0, 2);
        M(2, 1) = M(1, 2);
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
        es.computeDirect(M);
        const Eigen::Vector3d l = es.eigenvalues().cwiseMax(0.0);  // ascending
        const double sum = l.sum();
        if (!(sum > 0.0)) continue;
        Eigen::Vector3d nrm = es.eigenvectors().col(0);
        const Eigen::Vector3d pi(p[x][0], p[x][1], p[x][2]);
        if (pi.dot(nrm) > 0) nrm = -nrm;  // toward the camera
        const Eigen::Vector3d d = (pi - ref) - m;
        const double mag = l(0) / sum;                            // eq. 3.28
        kp[x] = static_cast<float>(d.dot(nrm) < 0 ? -mag : mag);  // eq. 3.29
        vp[x] = 255;
        if (np)
          np[x] = cv::Vec3f(static_cast<float>(nrm.x()), static_cast<float>(nrm.y()),
                            static_cast<float>(nrm.z()));
      }
    }
  });
  if (valid_mask) *valid_mask = valid;
  return kappa;
}

}  // namespace armeye
