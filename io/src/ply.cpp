#include "armeye/io/ply.hpp"

#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace armeye {
namespace {
std::runtime_error Error(const std::filesystem::path& path, const std::string& what) {
  return std::runtime_error(path.string() + ": " + what);
}
template <typename T>
void Put(std::string& buf, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));  // x86-64 and aarch64 are little-endian; PLY says so.
  buf.append(b, sizeof(T));
}
template <typename T>
T Get(const char*& p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  p += sizeof(T);
  return v;
}
}  // namespace

void WritePly(const std::filesystem::path& path, const PointCloud& cloud) {
  if (!cloud.IsConsistent()) throw Error(path, "cloud attributes differ in length from xyz");
  const bool rgb = !cloud.rgb.empty(), nrm = !cloud.normal.empty(), lab = !cloud.label.empty();
  std::ostringstream h;
  h << "ply\nformat binary_little_endian 1.0\ncomment armeye\nelement vertex " << cloud.size()
    << "\nproperty float x\nproperty float y\nproperty float z\n";
  if (rgb) h << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (nrm) h << "property float nx\nproperty float ny\nproperty float nz\n";
  if (lab) h << "property uint label\n";
  h << "end_header\n";
  std::string buf = h.str();
  buf.reserve(buf.size() + cloud.size() * 32);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    for (int k = 0; k < 3; ++k) Put<float>(buf, cloud.xyz_m[i][k]);
    if (rgb)
      for (int k = 0; k < 3; ++k) Put<std::uint8_t>(buf, cloud.rgb[i][static_cast<std::size_t>(k)]);
    if (nrm)
      for (int k = 0; k < 3; ++k) Put<float>(buf, cloud.normal[i][k]);
    if (lab) Put<std::uint32_t>(buf, cloud.label[i]);
  }
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(path, "cannot open for writing");
  out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  if (!out) throw Error(path, "short write");
}

PointCloud ReadPly(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, "cannot open");
  std::string line;
  std::size_t n = 0;
  bool rgb = false, nrm = false, lab = false, header_ok = false;
  std::getline(in, line);
  if (line != "ply") throw Error(path, "not a PLY file");
  while (std::getline(in, line)) {
    if (line == "end_header") {
      header_ok = true;
      break;
    }
    std::istringstream s(line);
    std::string a, b, c;
    s >> a >> b >> c;
    if (a == "format" && b != "binary_little_endian")
      throw Error(path, "only binary_little_endian");
    if (a == "element" && b == "vertex") n = std::stoul(c);
    if (a == "property" && c == "red") rgb = true;
    if (a == "property" && c == "nx") nrm = true;
    if (a == "property" && c == "label") lab = true;
  }
  if (!header_ok) throw Error(path, "header has no end_header");
  const std::size_t stride = 12 + (rgb ? 3 : 0) + (nrm ? 12 : 0) + (lab ? 4 : 0);
  std::string body(n * stride, '\0');
  in.read(body.data(), static_cast<std::streamsize>(body.size()));
  if (static_cast<std::size_t>(in.gcount()) != body.size())
    throw Error(path, "truncated: header promises " + std::to_string(n) + " vertices");
  PointCloud cloud;
  const char* p = body.data();
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector3f xyz;
    for (int k = 0; k < 3; ++k) xyz[k] = Get<float>(p);
    cloud.xyz_m.push_back(xyz);
    if (rgb) {
      std::array<std::uint8_t, 3> c3;
      for (auto& c : c3) c = Get<std::uint8_t>(p);
      cloud.rgb.push_back(c3);
    }
    if (nrm) {
      Eigen::Vector3f nn;
      for (int k = 0; k < 3; ++k) nn[k] = Get<float>(p);
      cloud.normal.push_back(nn);
    }
    if (lab) cloud.label.push_back(Get<std::uint32_t>(p));
  }
  return cloud;
}

}  // namespace armeye
