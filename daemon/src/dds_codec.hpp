// Pure codecs between armeye's interface values (armeye/daemon/interface.hpp) and the C samples
// idlc generates from daemon/idl/*.idl (ROS 2 message layouts). No DDS entities here.
//
// Encode* fill a zero-initialised sample with memory from dds_alloc; free it with
// dds_sample_free(sample, &<type>_desc, DDS_FREE_CONTENTS) (OwnedSample does). Decode* read a
// sample and return a value, or false with a sentence for content that breaks the contract
// (e.g. a PointCloud2 without float32 x, y, z).
#pragma once

#include <cstring>
#include <string>

#include "armeye/daemon/interface.hpp"
#include "armeye_msgs.h"
#include "sensor_msgs.h"
#include "vision_msgs.h"
#include "visualization_msgs.h"

namespace armeye::daemon::dds_codec {

/// A generated sample that frees its contents on destruction.
template <typename T>
class OwnedSample {
 public:
  explicit OwnedSample(const dds_topic_descriptor_t* desc) : desc_(desc) {
    std::memset(&sample_, 0, sizeof(sample_));
  }
  ~OwnedSample() { dds_sample_free(&sample_, desc_, DDS_FREE_CONTENTS); }
  OwnedSample(const OwnedSample&) = delete;
  OwnedSample& operator=(const OwnedSample&) = delete;
  T* get() { return &sample_; }
  T& operator*() { return sample_; }
  T* operator->() { return &sample_; }

 private:
  T sample_;
  const dds_topic_descriptor_t* desc_;
};

/// builtin_interfaces/Time <-> nanoseconds (negative stamps clamp to 0).
builtin_interfaces_msg_dds__Time_ EncodeTime(std::int64_t stamp_ns);
std::int64_t DecodeTime(const builtin_interfaces_msg_dds__Time_& t);

void EncodeRequest(const ScanRequest& in, armeye_msgs_msg_dds__ScanRequest_* out);
ScanRequest DecodeRequest(const armeye_msgs_msg_dds__ScanRequest_& in);

void EncodeResult(const ScanResult& in, armeye_msgs_msg_dds__ScanResult_* out);
ScanResult DecodeResult(const armeye_msgs_msg_dds__ScanResult_& in);

void EncodeStatus(const StatusReport& in, armeye_msgs_msg_dds__Status_* out);
StatusReport DecodeStatus(const armeye_msgs_msg_dds__Status_& in);

void EncodeJointStates(const JointStates& in, sensor_msgs_msg_dds__JointState_* out);
JointStates DecodeJointStates(const sensor_msgs_msg_dds__JointState_& in);

/// Box pose: centre and the rotation whose columns are the box axes (rows of OrientedBox::axes).
void EncodeDetections(const DetectionSet& in, vision_msgs_msg_dds__Detection3DArray_* out);
DetectionSet DecodeDetections(const vision_msgs_msg_dds__Detection3DArray_& in);

/// Fields x, y, z (float32), then rgb (float32 holding 0x00RRGGBB) and label (uint32) when the
/// cloud has them; height 1, little endian, is_dense when every point is finite.
void EncodeCloud(const LabelledCloud& in, sensor_msgs_msg_dds__PointCloud2_* out);
/// Reads any little-endian PointCloud2 with float32 x, y, z, taking rgb (float32 or uint32) and
/// label (uint32 or uint16) when present. False with a sentence otherwise.
bool DecodeCloud(const sensor_msgs_msg_dds__PointCloud2_& in, LabelledCloud* out,
                 std::string* error);

/// RViz markers: one DELETEALL, then a CUBE per box (handles orange, objects coloured by label)
/// and a TEXT_VIEW_FACING label above each.
void EncodeMarkers(const DetectionSet& handles, const DetectionSet& objects,
                   visualization_msgs_msg_dds__MarkerArray_* out);
/// A summary for `armeye listen`: per marker ns, id, type, action, position, scale, text.
nlohmann::json MarkersToJson(const visualization_msgs_msg_dds__MarkerArray_& in);

}  // namespace armeye::daemon::dds_codec
