// Fuzz target: V4L2 capture buffers (GREY, YUYV or MJPEG, any bytes, any length, any stamp) as a
// camera delivers them, through the driver's dequeue, validation and conversion to 8-bit gray.
// Beyond not crashing: a frame the driver accepts has the calibrated size and type, and a
// refused one is a Status with a one-line reason.
#include <linux/videodev2.h>

#include <fuzzer/FuzzedDataProvider.h>

#include <cstdio>
#include <cstdlib>

#include "armeye/drivers/v4l2.hpp"
#include "fuzz_support.hpp"
#include "v4l2_fake_device.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace armeye;
  FuzzedDataProvider in(data, size);
  testing::FakeV4l2Device::Config device;
  const std::uint32_t formats[] = {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG};
  device.formats = {formats[in.ConsumeIntegralInRange<int>(0, 2)]};
  device.row_padding = in.ConsumeIntegralInRange<std::uint32_t>(0, 7);
  device.monotonic_stamps = in.ConsumeBool();
  device.end_of_frame_stamps = in.ConsumeBool();
  auto dev = std::make_shared<testing::FakeV4l2Device>(device);

  V4l2Options options;
  options.device = device.path;
  options.calibration.width = 16;  // small frames: the decoder, not the copy, is under test
  options.calibration.height = 12;
  options.calibration.fx = options.calibration.fy = 20.0;
  options.calibration.cx = 7.5;
  options.calibration.cy = 5.5;
  std::unique_ptr<Camera> camera = MakeV4l2Camera(options, dev);
  const Status opened = camera->Open();
  if (!opened) {
    std::fprintf(stderr, "the fake device did not open: %s\n", opened.message().c_str());
    std::abort();
  }
  const std::int64_t stamp_ns = in.ConsumeIntegral<std::int64_t>();
  const bool error_flag = in.ConsumeIntegralInRange<int>(0, 15) == 0;
  const std::int64_t not_before_ns = in.ConsumeBool() ? 0 : in.ConsumeIntegral<std::int64_t>();
  dev->Deliver(in.ConsumeRemainingBytes<std::uint8_t>(), stamp_ns, error_flag);

  CameraFrame frame;
  const Status st = camera->Grab(not_before_ns, 0.001, &frame);
  if (st) {
    if (frame.image.cols != 16 || frame.image.rows != 12 || frame.image.type() != CV_8UC1) {
      std::fprintf(stderr, "accepted a frame of the wrong size or type\n");
      std::abort();
    }
  } else {
    armeye::fuzz::RequireOneLine("V4l2Camera::Grab", st.message());
  }
  camera->Close();
  if (dev->open_fds() != 0 || dev->mapped() != 0) {
    std::fprintf(stderr, "Close left descriptors or mappings behind\n");
    std::abort();
  }
  return 0;
}
