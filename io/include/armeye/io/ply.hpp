// Binary little-endian PLY clouds: x y z float, then optional red green blue uchar,
// nx ny nz float and label uint, in that order (what the writer emits and the reader takes).
#pragma once

#include <filesystem>

#include "armeye/core/cloud.hpp"

namespace armeye {

/// Writes the cloud with whichever attributes it has. Throws std::runtime_error naming the file.
void WritePly(const std::filesystem::path& path, const PointCloud& cloud);

/// Reads a PLY written by WritePly (binary little-endian, same property names and types).
PointCloud ReadPly(const std::filesystem::path& path);

}  // namespace armeye
