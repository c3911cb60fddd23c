#include "dds_codec.hpp"

#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace armeye::daemon::dds_codec {
namespace {

OrientedBox RotatedBox() {
  OrientedBox b;
  b.center_m = {0.5, -0.1, 0.9};
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, -0.5, 1.0).normalized()).toRotationMatrix();
  b.axes = R.transpose();  // rows are the axes
  b.size_m = {0.12, 0.03, 0.05};
  return b;
}

TEST(DdsCodec, TimeSplitsNanosecondsIntoSecondsAndRemainder) {
  const auto t = EncodeTime(1'700'000'000'123'456'789LL);
  EXPECT_EQ(t.sec, 1'700'000'000);
  EXPECT_EQ(t.nanosec, 123'456'789u);
  EXPECT_EQ(DecodeTime(t), 1'700'000'000'123'456'789LL);
  EXPECT_EQ(EncodeTime(-5).sec, 0);
}

TEST(DdsCodec, DetectionBoxRoundTripsThroughPoseAndSize) {
  DetectionSet in;
  in.frame_id = "base_link";
  in.stamp_ns = 42'000'000'001LL;
  in.detections.push_back({"req7/0", "door_handle", 0.8, RotatedBox(), 0});
  OwnedSample<vision_msgs_msg_dds__Detection3DArray_> s(
      &vision_msgs_msg_dds__Detection3DArray__desc);
  EncodeDetections(in, s.get());
  ASSERT_EQ(s->detections._length, 1u);
  EXPECT_STREQ(s->detections._buffer[0].results._buffer[0].hypothesis.class_id, "door_handle");
  EXPECT_DOUBLE_EQ(s->detections._buffer[0].bbox.size.x, 0.12);
  // The pose's x axis is the box's first axis.
  const auto& q = s->detections._buffer[0].bbox.center.orientation;
  const Eigen::Matrix3d R = Eigen::Quaterniond(q.w, q.x, q.y, q.z).toRotationMatrix();
  EXPECT_TRUE(R.col(0).isApprox(RotatedBox().axes.row(0).transpose(), 1e-12));

  const DetectionSet out = DecodeDetections(*s);
  EXPECT_EQ(out.frame_id, "base_link");
  EXPECT_EQ(out.stamp_ns, in.stamp_ns);
  ASSERT_EQ(out.detections.size(), 1u);
  EXPECT_EQ(out.detections[0].id, "req7/0");
  EXPECT_DOUBLE_EQ(out.detections[0].score, 0.8);
  EXPECT_TRUE(out.detections[0].box.axes.isApprox(in.detections[0].box.axes, 1e-12));
  EXPECT_TRUE(out.detections[0].box.center_m.isApprox(in.detections[0].box.center_m));
  EXPECT_TRUE(out.detections[0].box.size_m.isApprox(in.detections[0].box.size_m));
}

TEST(DdsCodec, CloudHasXyzRgbLabelFieldsInPclLayout) {
  LabelledCloud in;
  in.stamp_ns = 5;
  in.cloud.xyz_m = {{1.0f, 2.0f, 3.0f}, {-0.5f, 0.25f, 0.125f}};
  in.cloud.rgb = {{{255, 16, 1}}, {{0, 0, 0}}};
  in.cloud.label = {3, 0};
  OwnedSample<sensor_msgs_msg_dds__PointCloud2_> s(&sensor_msgs_msg_dds__PointCloud2__desc);
  EncodeCloud(in, s.get());
  ASSERT_EQ(s->fields._length, 5u);
  const char* names[] = {"x", "y", "z", "rgb", "label"};
  const std::uint8_t types[] = {7, 7, 7, 7, 6};
  for (std::uint32_t i = 0; i < 5; ++i) {
    EXPECT_STREQ(s->fields._buffer[i].name, names[i]);
    EXPECT_EQ(s->fields._buffer[i].offset, 4 * i);
    EXPECT_EQ(s->fields._buffer[i].datatype, types[i]);
    EXPECT_EQ(s->fields._buffer[i].count, 1u);
  }
  EXPECT_EQ(s->point_step, 20u);
  EXPECT_EQ(s->row_step, 40u);
  EXPECT_EQ(s->height, 1u);
  EXPECT_EQ(s->width, 2u);
  EXPECT_TRUE(s->is_dense);
  EXPECT_FALSE(s->is_bigendian);
  // Point 0: x = 1.0f (0x3f800000 LE), rgb = 0x00ff1001 LE, label 3.
  const std::uint8_t* p = s->data._buffer;
  EXPECT_EQ(p[0], 0x00);
  EXPECT_EQ(p[3], 0x3f);
  EXPECT_EQ(p[12], 0x01);
  EXPECT_EQ(p[13], 0x10);
  EXPECT_EQ(p[14], 0xff);
  EXPECT_EQ(p[15], 0x00);
  EXPECT_EQ(p[16], 3);

  LabelledCloud out;
  std::string error;
  ASSERT_TRUE(DecodeCloud(*s, &out, &error)) << error;
  ASSERT_EQ(out.cloud.size(), 2u);
  EXPECT_EQ(out.cloud.xyz_m[1], in.cloud.xyz_m[1]);
  EXPECT_EQ(out.cloud.rgb[0], in.cloud.rgb[0]);
  EXPECT_EQ(out.cloud.label, in.cloud.label);
}

TEST(DdsCodec, CloudWithoutXyzOrWithShortDataIsRejectedWithReason) {
  LabelledCloud in;
  in.cloud.xyz_m = {{1.0f, 2.0f, 3.0f}};
  OwnedSample<sensor_msgs_msg_dds__PointCloud2_> s(&sensor_msgs_msg_dds__PointCloud2__desc);
  EncodeCloud(in, s.get());
  s->width = 3;  // claims three points, holds one
  LabelledCloud out;
  std::string error;
  EXPECT_FALSE(DecodeCloud(*s, &out, &error));
  EXPECT_NE(error.find("data holds 12 bytes"), std::string::npos) << error;
  s->width = 1;
  s->fields._buffer[2].datatype = 8;  // z as float64
  EXPECT_FALSE(DecodeCloud(*s, &out, &error));
  EXPECT_NE(error.find("float32 fields x, y and z"), std::string::npos) << error;
}

TEST(DdsCodec, RequestAndResultRoundTripEveryField) {
  ScanRequest rq{"abc", 2, 17, 23, 99};
  OwnedSample<armeye_msgs_msg_dds__ScanRequest_> sq(&armeye_msgs_msg_dds__ScanRequest__desc);
  EncodeRequest(rq, sq.get());
  const ScanRequest rq2 = DecodeRequest(*sq);
  EXPECT_EQ(rq2.request_id, "abc");
  EXPECT_EQ(rq2.mode, 2);
  EXPECT_EQ(rq2.seed_u, 17);
  EXPECT_EQ(rq2.seed_v, 23);
  EXPECT_EQ(rq2.stamp_ns, 99);

  ScanResult r;
  r.request_id = "abc";
  r.mode = 1;
  r.status = ResultStatus::kFailed;
  r.message = "depth: no valid pixels";
  r.scan_path = "/var/lib/armeyed/scans/x";
  r.objects = 4;
  r.timings = {0.1, 1.0, 0.3, 0.2, 0.01, 1.61};
  OwnedSample<armeye_msgs_msg_dds__ScanResult_> sr(&armeye_msgs_msg_dds__ScanResult__desc);
  EncodeResult(r, sr.get());
  const ScanResult r2 = DecodeResult(*sr);
  EXPECT_EQ(r2.status, ResultStatus::kFailed);
  EXPECT_EQ(r2.message, r.message);
  EXPECT_EQ(r2.scan_path, r.scan_path);
  EXPECT_EQ(r2.objects, 4u);
  EXPECT_DOUBLE_EQ(r2.timings.reconstruction_s, 0.3);
  EXPECT_DOUBLE_EQ(r2.timings.total_s, 1.61);
}

TEST(DdsCodec, MarkersStartWithDeleteAllThenCubeAndTextPerBox) {
  DetectionSet handles;
  handles.detections.push_back({"r/0", "door_handle", 1.0, RotatedBox(), 0});
  DetectionSet objects;
  OwnedSample<visualization_msgs_msg_dds__MarkerArray_> s(
      &visualization_msgs_msg_dds__MarkerArray__desc);
  EncodeMarkers(handles, objects, s.get());
  ASSERT_EQ(s->markers._length, 3u);
  EXPECT_EQ(s->markers._buffer[0].action, visualization_msgs_msg_dds__Marker_Constants_DELETEALL_);
  EXPECT_EQ(s->markers._buffer[1].type, visualization_msgs_msg_dds__Marker_Constants_CUBE_);
  EXPECT_DOUBLE_EQ(s->markers._buffer[1].scale.x, 0.12);
  EXPECT_EQ(s->markers._buffer[2].type,
            visualization_msgs_msg_dds__Marker_Constants_TEXT_VIEW_FACING_);
  EXPECT_STREQ(s->markers._buffer[2].text, "handle");
  const nlohmann::json j = MarkersToJson(*s);
  EXPECT_EQ(j["markers"].size(), 3u);
}

}  // namespace
}  // namespace armeye::daemon::dds_codec
