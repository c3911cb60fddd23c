// The segmentation parameter files. params.yaml (chapter 3): what `armeye learn` writes and
// `armeye segment`, `armeye eval segment`, `armeye learn` and armeyed
// (daemon.processing.segment_params) read. A YAML map of parameter name -> number, the keys of
// SetSegmentParam (perception/segment.hpp); keys not given keep the SegmentParams defaults.
// configs/segment_params.yaml is an example. oneclick_params.yaml (chapter 4): below.
#pragma once

#include <string>

#include "armeye/perception/segment.hpp"
#include "armeye/perception/segment_oneclick.hpp"

namespace armeye {

/// The defaults when `path` is empty, else the file's values over the defaults, validated as a
/// whole (SegmentParams::IsValid). Throws std::runtime_error "<path>: <key>: <problem>" for an
/// unreadable file, a non-map, an unknown key, a non-number or an out-of-range value.
/// Thread-safe.
SegmentParams ReadSegmentParamsFile(const std::string& path);

/// The one-click parameter file (oneclick_params.yaml) of `armeye segment --seed`, `armeye eval
/// segment-suite` and armeyed (daemon.processing.oneclick_params): a YAML map of the keys of
/// SetOneClickOption (perception/segment_oneclick.hpp) over the OneClickOptions defaults
/// (configs/oneclick_params.yaml lists them all). `method` and `ch3` keep their defaults: the
/// caller sets them. The defaults when `path` is empty; throws as ReadSegmentParamsFile does.
OneClickOptions ReadOneClickOptionsFile(const std::string& path);

}  // namespace armeye
