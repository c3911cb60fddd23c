#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "armeye/drivers/arm_clock.hpp"
#include "armeye/drivers/v4l2.hpp"
#include "v4l2_fake_device.hpp"

namespace armeye {
namespace {

using testing::FakeV4l2Device;

V4l2Options Options(const std::string& format = "auto") {
  V4l2Options o;
  o.device = "/dev/video7";
  o.pixel_format = format;
  o.calibration.width = 64;
  o.calibration.height = 48;
  o.calibration.fx = o.calibration.fy = 100.0;
  o.calibration.cx = 31.5;
  o.calibration.cy = 23.5;
  return o;
}

cv::Mat Pattern(int seed = 0) {
  cv::Mat m(48, 64, CV_8UC1);
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c)
      m.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>((r * 7 + c * 3 + seed) % 251);
  return m;
}

double MaxDiff(const cv::Mat& a, const cv::Mat& b) {
  return cv::norm(a, b, cv::NORM_INF);
}

struct Rig {
  explicit Rig(FakeV4l2Device::Config c, const std::string& format = "auto")
      : dev(std::make_shared<FakeV4l2Device>(std::move(c))),
        cam(MakeV4l2Camera(Options(format), dev)) {}
  std::shared_ptr<FakeV4l2Device> dev;
  std::unique_ptr<Camera> cam;
};

TEST(V4l2Camera, GreyFramesArriveExactlyDespitePaddedRows) {
  FakeV4l2Device::Config c;
  c.row_padding = 13;
  Rig rig(c);
  ASSERT_TRUE(rig.cam->Open());
  EXPECT_EQ(rig.dev->bytesperline(), 64u + 13u);
  EXPECT_TRUE(rig.dev->streaming());
  const std::int64_t t = MonotonicNowNs();
  ASSERT_TRUE(rig.dev->Deliver(rig.dev->Encode(Pattern()), t));
  CameraFrame f;
  const Status st = rig.cam->Grab(0, 1.0, &f);
  ASSERT_TRUE(st) << st.message();
  ASSERT_EQ(f.image.type(), CV_8UC1);
  EXPECT_EQ(MaxDiff(f.image, Pattern()), 0.0);
  EXPECT_EQ(f.stamp_ns / 1000, t / 1000);  // microsecond timestamps of the buffer
  EXPECT_NE(rig.cam->description().find("GREY 64x48"), std::string::npos) << rig.cam->description();
}

TEST(V4l2Camera, YuyvFramesBecomeTheirLumaPlane) {
  FakeV4l2Device::Config c;
  c.formats = {V4L2_PIX_FMT_YUYV};
  Rig rig(c);
  ASSERT_TRUE(rig.cam->Open());
  ASSERT_TRUE(rig.dev->Deliver(rig.dev->Encode(Pattern(5)), MonotonicNowNs()));
  CameraFrame f;
  ASSERT_TRUE(rig.cam->Grab(0, 1.0, &f));
  EXPECT_EQ(MaxDiff(f.image, Pattern(5)), 0.0);
}

TEST(V4l2Camera, MjpegFramesAreDecodedToGray) {
  FakeV4l2Device::Config c;
  c.formats = {V4L2_PIX_FMT_MJPEG};
  Rig rig(c);
  ASSERT_TRUE(rig.cam->Open());
  cv::Mat smooth(48, 64, CV_8UC1);
  for (int r = 0; r < 48; ++r)
    for (int col = 0; col < 64; ++col)
      smooth.at<std::uint8_t>(r, col) = static_cast<std::uint8_t>(60 + 2 * col + r);
  ASSERT_TRUE(rig.dev->Deliver(rig.dev->Encode(smooth), MonotonicNowNs()));
  CameraFrame f;
  ASSERT_TRUE(rig.cam->Grab(0, 1.0, &f));
  EXPECT_LE(MaxDiff(f.image, smooth), 3.0);  // JPEG at quality 100
}

TEST(V4l2Camera, AutoFormatPrefersGreyThenYuyvThenMjpeg) {
  FakeV4l2Device::Config c;
  c.formats = {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV};
  Rig rig(c);
  ASSERT_TRUE(rig.cam->Open());
  EXPECT_EQ(rig.dev->pixelformat(), static_cast<std::uint32_t>(V4L2_PIX_FMT_YUYV));
  c.formats = {V4L2_PIX_FMT_MJPEG};
  Rig only_mjpeg(c);
  ASSERT_TRUE(only_mjpeg.cam->Open());
  EXPECT_EQ(only_mjpeg.dev->pixelformat(), static_cast<std::uint32_t>(V4L2_PIX_FMT_MJPEG));
}

TEST(V4l2Camera, RefusesAFormatTheDeviceDoesNotOfferAndSaysWhatItOffers) {
  FakeV4l2Device::Config c;
  c.formats = {V4L2_PIX_FMT_YUYV};
  Rig rig(c, "GREY");
  const Status st = rig.cam->Open();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("/dev/video7"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("offers YUYV"), std::string::npos) << st.message();
  EXPECT_EQ(rig.dev->open_fds(), 0);  // the failed open released the device

  c.formats = {V4L2_PIX_FMT_RGB24};
  Rig none(c);
  EXPECT_FALSE(none.cam->Open());
}

TEST(V4l2Camera, RefusesADriverThatChangesTheCalibratedSize) {
  FakeV4l2Device::Config c;
  c.give_width = 640;
  Rig rig(c);
  const Status st = rig.cam->Open();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("driver gave 640x48"), std::string::npos) << st.message();
}

TEST(V4l2Camera, RefusesDevicesWithoutStreamingAndMissingDevices) {
  FakeV4l2Device::Config c;
  c.streaming = false;
  Rig rig(c);
  const Status st = rig.cam->Open();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("streaming"), std::string::npos) << st.message();

  FakeV4l2Device::Config other;
  other.path = "/dev/video3";
  Rig missing(other);
  const Status m = missing.cam->Open();
  ASSERT_FALSE(m);
  EXPECT_NE(m.message().find("camera /dev/video7: open:"), std::string::npos) << m.message();
}

TEST(V4l2Camera, ReportsATimeoutWhenNoFrameArrives) {
  Rig rig(FakeV4l2Device::Config{});
  ASSERT_TRUE(rig.cam->Open());
  CameraFrame f;
  const Status st = rig.cam->Grab(0, 0.25, &f);
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("no frame within 0.25 s"), std::string::npos) << st.message();
  EXPECT_GE(rig.dev->last_poll_timeout_ms(), 240);
  EXPECT_LE(rig.dev->last_poll_timeout_ms(), 250);
}

TEST(V4l2Camera, SkipsFramesExposedBeforeTheRequestAndCorruptFrames) {
  Rig rig(FakeV4l2Device::Config{});
  ASSERT_TRUE(rig.cam->Open());
  const std::int64_t settled = MonotonicNowNs();
  ASSERT_TRUE(rig.dev->Deliver(rig.dev->Encode(Pattern(1)), settled - 30000000));    // stale
  ASSERT_TRUE(rig.dev->Deliver(rig.dev->Encode(Pattern(2)), settled + 1000, true));  // ERROR flag
  std::vector<std::uint8_t> short_frame = rig.dev->Encode(Pattern(3));
  short_frame.resize(100);
  ASSERT_TRUE(rig.dev->Deliver(short_frame, settled + 2000));  // truncated
  ASSERT_TRUE(rig.dev->Deliver(rig.dev->Encode(Pattern(4)), settled + 3000));
  CameraFrame f;
  ASSERT_TRUE(rig.cam->Grab(settled, 1.0, &f));
  EXPECT_EQ(MaxDiff(f.image, Pattern(4)), 0.0);
  EXPECT_EQ(f.sequence, 3u);
  EXPECT_EQ(rig.dev->queued(), 4u);  // every buffer went back to the driver

  // Only stale frames: a timeout that says why.
  ASSERT_TRUE(rig.dev->Deliver(rig.dev->Encode(Pattern(1)), settled - 1000));
  const Status st = rig.cam->Grab(settled, 0.05, &f);
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("dropped 1 older than requested"), std::string::npos) << st.message();
}

// Found by tests/fuzz/fuzz_v4l2_buffers: an MJPEG buffer "FF D8" + not a marker, with "DICM" at
// offset 128, went to OpenCV's DICOM decoder, which asserted and aborted the process.
TEST(V4l2Camera, AnMjpegBufferThatIsNoJpegIsACorruptFrameNotACrash) {
  FakeV4l2Device::Config c;
  c.formats = {V4L2_PIX_FMT_MJPEG};
  Rig rig(c);
  ASSERT_TRUE(rig.cam->Open());
  std::vector<std::uint8_t> dicom(200, 0xFF);
  dicom[1] = 0xD8;
  dicom[2] = 0x01;
  const char magic[] = "DICM";
  std::copy(magic, magic + 4, dicom.begin() + 128);
  const std::int64_t now = MonotonicNowNs();
  ASSERT_TRUE(rig.dev->Deliver(dicom, now + 1000));
  CameraFrame f;
  const Status st = rig.cam->Grab(now, 0.05, &f);
  EXPECT_FALSE(st);  // no good frame arrived; the process is still here
  EXPECT_EQ(rig.dev->queued(), 4u);
}

// Found by tests/fuzz/fuzz_v4l2_buffers: a negative driver stamp overflowed the conversion.
TEST(V4l2Camera, AGarbageDriverTimestampFallsBackToTheDequeueTime) {
  FakeV4l2Device::Config c;
  c.end_of_frame_stamps = true;
  Rig rig(c);
  ASSERT_TRUE(rig.cam->Open());
  const std::int64_t before = MonotonicNowNs();
  ASSERT_TRUE(rig.dev->Deliver(rig.dev->Encode(Pattern()), -9223372036854775000LL));
  CameraFrame f;
  ASSERT_TRUE(rig.cam->Grab(0, 1.0, &f));
  EXPECT_GE(f.stamp_ns, before - 1000000000LL);  // at most a frame interval before dequeue
  EXPECT_LE(f.stamp_ns, MonotonicNowNs());
}

TEST(V4l2Camera, EndOfFrameStampsAreMovedToTheStartOfExposure) {
  FakeV4l2Device::Config c;
  c.end_of_frame_stamps = true;
  c.fps = 20;  // 50 ms frames
  Rig rig(c);
  ASSERT_TRUE(rig.cam->Open());
  const std::int64_t t = 5000000000LL;
  ASSERT_TRUE(rig.dev->Deliver(rig.dev->Encode(Pattern()), t));
  CameraFrame f;
  ASSERT_TRUE(rig.cam->Grab(0, 1.0, &f));
  EXPECT_EQ(f.stamp_ns, t - 50000000LL);
}

TEST(V4l2Camera, UsesTheDequeueTimeWhenStampsAreNotMonotonic) {
  FakeV4l2Device::Config c;
  c.monotonic_stamps = false;
  c.fps = 1000;
  Rig rig(c);
  ASSERT_TRUE(rig.cam->Open());
  ASSERT_TRUE(rig.dev->Deliver(rig.dev->Encode(Pattern()), 123));  // a wall-clock-ish stamp
  const std::int64_t before = MonotonicNowNs();
  CameraFrame f;
  ASSERT_TRUE(rig.cam->Grab(0, 1.0, &f));
  EXPECT_GE(f.stamp_ns, before - 1000000);
  EXPECT_LE(f.stamp_ns, MonotonicNowNs());
}

TEST(V4l2Camera, StreamsLongerThanItsBufferCount) {
  Rig rig(FakeV4l2Device::Config{});
  ASSERT_TRUE(rig.cam->Open());
  int n = 0;
  rig.dev->on_idle_poll = [&] {
    rig.dev->Deliver(rig.dev->Encode(Pattern(n++)), MonotonicNowNs());
  };
  for (int k = 0; k < 20; ++k) {
    CameraFrame f;
    ASSERT_TRUE(rig.cam->Grab(0, 1.0, &f)) << "frame " << k;
    EXPECT_EQ(MaxDiff(f.image, Pattern(k)), 0.0);
  }
}

TEST(V4l2Camera, AVanishedDeviceFailsEveryGrabAndCloseStillReleasesIt) {
  Rig rig(FakeV4l2Device::Config{});
  ASSERT_TRUE(rig.cam->Open());
  EXPECT_EQ(rig.dev->mapped(), 4);
  rig.dev->Unplug();
  CameraFrame f;
  const Status st = rig.cam->Grab(0, 1.0, &f);
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("vanished (ENODEV)"), std::string::npos) << st.message();
  const Status again = rig.cam->Grab(0, 1.0, &f);
  ASSERT_FALSE(again);
  EXPECT_NE(again.message().find("vanished"), std::string::npos);
  rig.cam->Close();
  EXPECT_EQ(rig.dev->mapped(), 0);
  EXPECT_EQ(rig.dev->open_fds(), 0);
  rig.cam->Close();               // idempotent
  EXPECT_FALSE(rig.cam->Open());  // still gone
}

TEST(V4l2Options, RejectsBadSettingsWithTheKey) {
  V4l2Options o = Options("RGB3");
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("camera.pixel_format"), std::string::npos);
  o = Options();
  o.buffers = 1;
  EXPECT_FALSE(o.IsValid(&why));
  o = Options();
  o.calibration.fx = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THROW(MakeV4l2Camera(o), std::invalid_argument);
}

}  // namespace
}  // namespace armeye
