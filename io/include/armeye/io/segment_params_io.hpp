// The segmentation parameter file (params.yaml): what `armeye learn` writes and `armeye segment`,
// `armeye eval segment`, `armeye learn` and armeyed (daemon.processing.segment_params) read. A
// YAML map of parameter name -> number, the keys of SetSegmentParam (perception/segment.hpp);
// keys not given keep the SegmentParams defaults. configs/segment_params.yaml is an example.
#pragma once

#include <string>

#include "armeye/perception/segment.hpp"

namespace armeye {

/// The defaults when `path` is empty, else the file's values over the defaults, validated as a
/// whole (SegmentParams::IsValid). Throws std::runtime_error "<path>: <key>: <problem>" for an
/// unreadable file, a non-map, an unknown key, a non-number or an out-of-range value.
/// Thread-safe.
SegmentParams ReadSegmentParamsFile(const std::string& path);

}  // namespace armeye
