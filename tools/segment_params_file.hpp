// The params.yaml reader of `segment`, `eval segment` and `learn`: now in armeye_io
// (armeye/io/segment_params_io.hpp, shared with armeyed); this name stays for the commands.
#pragma once

#include "armeye/io/segment_params_io.hpp"

namespace armeye::cli {

using armeye::ReadOneClickOptionsFile;
using armeye::ReadSegmentParamsFile;

}  // namespace armeye::cli
