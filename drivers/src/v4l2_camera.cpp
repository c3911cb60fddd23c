#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "armeye/drivers/arm_clock.hpp"
#include "armeye/drivers/v4l2.hpp"

namespace armeye {

namespace {

class LinuxSyscalls : public V4l2Syscalls {
 public:
  int Open(const char* path, int flags) override { return ::open(path, flags); }
  int Close(int fd) override { return ::close(fd); }
  int Ioctl(int fd, unsigned long request, void* arg) override { return ::ioctl(fd, request, arg); }
  void* Mmap(std::size_t length, int prot, int flags, int fd, off_t offset) override {
    return ::mmap(nullptr, length, prot, flags, fd, offset);
  }
  int Munmap(void* addr, std::size_t length) override { return ::munmap(addr, length); }
  int Poll(int fd, short events, int timeout_ms, short* revents) override {
    pollfd p{fd, events, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    *revents = p.revents;
    return r;
  }
};

std::string FourccText(std::uint32_t f) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i)
    s[static_cast<std::size_t>(i)] = static_cast<char>((f >> (8 * i)) & 0xff);
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

std::uint32_t FourccFromText(const std::string& s) {
  if (s == "GREY") return V4L2_PIX_FMT_GREY;
  if (s == "YUYV") return V4L2_PIX_FMT_YUYV;
  if (s == "MJPG" || s == "MJPEG") return V4L2_PIX_FMT_MJPEG;
  return 0;
}

class V4l2Camera : public Camera {
 public:
  V4l2Camera(V4l2Options o, std::shared_ptr<V4l2Syscalls> sys)
      : o_(std::move(o)), sys_(std::move(sys)) {}
  ~V4l2Camera() override { Close(); }

  Status Open() override;
  Status Grab(std::int64_t not_before_ns, double timeout_s, CameraFrame* frame) override;
  void Close() override;
  const PinholeCamera& calibration() const override { return o_.calibration; }
  std::string description() const override { return description_; }

 private:
  struct Buffer {
    void* data = nullptr;
    std::size_t length = 0;
  };
  Status Fail(const std::string& what) {
    return Status::Error("camera " + o_.device + ": " + what);
  }
  Status Errno(const std::string& call) {
    const int e = errno;
    if (e == ENODEV) {
      vanished_ = true;
      return Fail(call + ": device vanished (ENODEV)");
    }
    return Fail(call + ": " + std::strerror(e));
  }
  int Xioctl(unsigned long request, void* arg) {
    int r;
    do {
      r = sys_->Ioctl(fd_, request, arg);
    } while (r == -1 && errno == EINTR);
    return r;
  }
  bool Convert(const Buffer& b, std::size_t bytesused, cv::Mat* out) const;

  V4l2Options o_;
  std::shared_ptr<V4l2Syscalls> sys_;
  int fd_ = -1;
  bool streaming_ = false;
  bool vanished_ = false;
  std::vector<Buffer> buffers_;
  std::uint32_t pixfmt_ = 0;
  std::uint32_t bytesperline_ = 0;
  std::int64_t frame_interval_ns_ = 0;
  std::string description_;
  std::uint64_t dropped_stale_ = 0, dropped_corrupt_ = 0;
};

Status V4l2Camera::Open() {
  if (fd_ >= 0) return Status::Ok();
  vanished_ = false;
  fd_ = sys_->Open(o_.device.c_str(), O_RDWR | O_NONBLOCK);
  if (fd_ < 0) return Errno("open");
  auto fail_closed = [&](Status st) {
    Close();
    return st;
  };

  v4l2_capability cap{};
  if (Xioctl(VIDIOC_QUERYCAP, &cap) < 0) return fail_closed(Errno("VIDIOC_QUERYCAP"));
  const std::uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) return fail_closed(Fail("not a video capture device"));
  if (!(caps & V4L2_CAP_STREAMING))
    return fail_closed(Fail("does not support streaming (mmap) I/O"));

  // Formats the device offers.
  std::vector<std::uint32_t> offered;
  for (std::uint32_t i = 0;; ++i) {
    v4l2_fmtdesc d{};
    d.index = i;
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (Xioctl(VIDIOC_ENUM_FMT, &d) < 0) {
      if (errno == EINVAL) break;
      return fail_closed(Errno("VIDIOC_ENUM_FMT"));
    }
    offered.push_back(d.pixelformat);
  }
  auto offers = [&](std::uint32_t f) {
    return std::find(offered.begin(), offered.end(), f) != offered.end();
  };
  std::string offered_text;
  for (std::uint32_t f : offered)
    offered_text += (offered_text.empty() ? "" : ", ") + FourccText(f);
  if (offered_text.empty()) offered_text = "none";
  pixfmt_ = 0;
  if (o_.pixel_format == "auto") {
    for (std::uint32_t f : {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG})
      if (offers(f)) {
        pixfmt_ = f;
        break;
      }
    if (!pixfmt_)
      return fail_closed(Fail("offers none of GREY, YUYV, MJPG (it offers " + offered_text + ")"));
  } else {
    pixfmt_ = FourccFromText(o_.pixel_format);
    if (!offers(pixfmt_))
      return fail_closed(
          Fail("does not offer " + o_.pixel_format + " (it offers " + offered_text + ")"));
  }

  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = static_cast<std::uint32_t>(o_.calibration.width);
  fmt.fmt.pix.height = static_cast<std::uint32_t>(o_.calibration.height);
  fmt.fmt.pix.pixelformat = pixfmt_;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (Xioctl(VIDIOC_S_FMT, &fmt) < 0) return fail_closed(Errno("VIDIOC_S_FMT"));
  if (fmt.fmt.pix.pixelformat != pixfmt_)
    return fail_closed(Fail("VIDIOC_S_FMT: asked for " + FourccText(pixfmt_) + ", driver chose " +
                            FourccText(fmt.fmt.pix.pixelformat)));
  if (fmt.fmt.pix.width != static_cast<std::uint32_t>(o_.calibration.width) ||
      fmt.fmt.pix.height != static_cast<std::uint32_t>(o_.calibration.height)) {
    std::ostringstream s;
    s << "VIDIOC_S_FMT: asked for " << o_.calibration.width << "x" << o_.calibration.height
      << ", driver gave " << fmt.fmt.pix.width << "x" << fmt.fmt.pix.height
      << " (the calibration is for the size asked for)";
    return fail_closed(Fail(s.str()));
  }
  const std::uint32_t bpp = pixfmt_ == V4L2_PIX_FMT_YUYV ? 2 : 1;
  bytesperline_ = fmt.fmt.pix.bytesperline;
  if (pixfmt_ != V4L2_PIX_FMT_MJPEG) {
    if (bytesperline_ == 0) bytesperline_ = fmt.fmt.pix.width * bpp;
    if (bytesperline_ < fmt.fmt.pix.width * bpp)
      return fail_closed(Fail("VIDIOC_S_FMT: bytesperline " + std::to_string(bytesperline_) +
                              " is shorter than a row"));
  }

  if (o_.fps > 0.0) {
    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator =
        static_cast<std::uint32_t>(std::lround(o_.fps * 1000.0));
    if (Xioctl(VIDIOC_S_PARM, &parm) < 0 && errno != EINVAL && errno != ENOTTY)
      return fail_closed(Errno("VIDIOC_S_PARM"));
  }
  {
    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    frame_interval_ns_ = 0;
    if (Xioctl(VIDIOC_G_PARM, &parm) == 0 && parm.parm.capture.timeperframe.denominator > 0)
      frame_interval_ns_ = static_cast<std::int64_t>(parm.parm.capture.timeperframe.numerator) *
                           1000000000LL / parm.parm.capture.timeperframe.denominator;
    else if (o_.fps > 0.0)
      frame_interval_ns_ = static_cast<std::int64_t>(1e9 / o_.fps);
  }

  v4l2_requestbuffers req{};
  req.count = static_cast<std::uint32_t>(o_.buffers);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (Xioctl(VIDIOC_REQBUFS, &req) < 0) return fail_closed(Errno("VIDIOC_REQBUFS"));
  if (req.count < 2)
    return fail_closed(Fail("VIDIOC_REQBUFS: driver gave " + std::to_string(req.count) +
                            " buffers, need at least 2"));
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (Xioctl(VIDIOC_QUERYBUF, &b) < 0) return fail_closed(Errno("VIDIOC_QUERYBUF"));
    void* p = sys_->Mmap(b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
    if (p == MAP_FAILED) return fail_closed(Errno("mmap buffer " + std::to_string(i)));
    buffers_.push_back({p, b.length});
  }
  for (std::uint32_t i = 0; i < buffers_.size(); ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (Xioctl(VIDIOC_QBUF, &b) < 0) return fail_closed(Errno("VIDIOC_QBUF"));
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Xioctl(VIDIOC_STREAMON, &type) < 0) return fail_closed(Errno("VIDIOC_STREAMON"));
  streaming_ = true;
  std::ostringstream d;
  d << o_.device << " (" << reinterpret_cast<const char*>(cap.driver) << " \""
    << reinterpret_cast<const char*>(cap.card) << "\", " << FourccText(pixfmt_) << " "
    << o_.calibration.width << "x" << o_.calibration.height << ", " << buffers_.size()
    << " buffers)";
  description_ = d.str();
  return Status::Ok();
}

bool V4l2Camera::Convert(const Buffer& b, std::size_t bytesused, cv::Mat* out) const {
  const int w = o_.calibration.width, h = o_.calibration.height;
  const auto* src = static_cast<const std::uint8_t*>(b.data);
  if (bytesused > b.length) return false;
  if (pixfmt_ == V4L2_PIX_FMT_MJPEG) {
    // SOI and the next marker's 0xFF, the signature OpenCV's JPEG decoder claims: without it
    // imdecode offers the bytes to its other decoders (GDCM asserts on "DICM" at offset 128).
    if (bytesused < 4 || src[0] != 0xFF || src[1] != 0xD8 || src[2] != 0xFF) return false;
    const cv::Mat raw(1, static_cast<int>(bytesused), CV_8UC1, const_cast<std::uint8_t*>(src));
    cv::Mat img;
    try {
      img = cv::imdecode(raw, cv::IMREAD_GRAYSCALE);
    } catch (const cv::Exception&) {
      return false;
    }
    if (img.empty() || img.cols != w || img.rows != h) return false;
    *out = img;
    return true;
  }
  const std::size_t bpp = pixfmt_ == V4L2_PIX_FMT_YUYV ? 2 : 1;
  const std::size_t need = static_cast<std::size_t>(bytesperline_) * (h - 1) + bpp * w;
  if (bytesused < need) return false;  // short frame
  out->create(h, w, CV_8UC1);
  for (int r = 0; r < h; ++r) {
    const std::uint8_t* row = src + static_cast<std::size_t>(r) * bytesperline_;
    std::uint8_t* dst = out->ptr<std::uint8_t>(r);
    if (bpp == 1) {
      std::memcpy(dst, row, static_cast<std::size_t>(w));
    } else {
      for (int c = 0; c < w; ++c) dst[c] = row[2 * c];  // Y0 U Y1 V: luma at even bytes
    }
  }
  return true;
}

Status V4l2Camera::Grab(std::int64_t not_before_ns, double timeout_s, CameraFrame* frame) {
  if (vanished_) return Fail("device vanished (ENODEV); reopen it");
  if (fd_ < 0 || !streaming_) return Fail("not open");
  const std::int64_t deadline = MonotonicNowNs() + static_cast<std::int64_t>(timeout_s * 1e9);
  const std::uint64_t stale0 = dropped_stale_, corrupt0 = dropped_corrupt_;
  while (true) {
    const std::int64_t now = MonotonicNowNs();
    const int remaining_ms =
        static_cast<int>(std::max<std::int64_t>(0, (deadline - now + 999999) / 1000000));
    short revents = 0;
    const int pr = sys_->Poll(fd_, POLLIN, remaining_ms, &revents);
    if (pr < 0) {
      if (errno == EINTR) continue;
      return Errno("poll");
    }
    if (pr == 0) {
      std::ostringstream s;
      s << "no frame within " << timeout_s << " s";
      if (dropped_stale_ > stale0 || dropped_corrupt_ > corrupt0)
        s << " (dropped " << dropped_stale_ - stale0 << " older than requested, "
          << dropped_corrupt_ - corrupt0 << " corrupt)";
      return Fail(s.str());
    }
    if (revents & POLLNVAL) return Fail("poll: descriptor not open (POLLNVAL)");
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (Xioctl(VIDIOC_DQBUF, &b) < 0) {
      if (errno == EAGAIN) {
        if (revents & (POLLERR | POLLHUP)) return Fail("poll: device error (POLLERR)");
        continue;
      }
      return Errno("VIDIOC_DQBUF");
    }
    const std::int64_t dequeued = MonotonicNowNs();
    if (b.index >= buffers_.size()) return Fail("VIDIOC_DQBUF: buffer index out of range");
    std::int64_t stamp = dequeued;
    // A driver stamp outside [0, ~292 years) or with tv_usec out of range is not a time: it is
    // treated as no stamp (found by tests/fuzz/fuzz_v4l2_buffers: the arithmetic overflowed).
    const bool stamp_sane = b.timestamp.tv_sec >= 0 && b.timestamp.tv_sec < 9000000000LL &&
                            b.timestamp.tv_usec >= 0 && b.timestamp.tv_usec < 1000000;
    if (stamp_sane &&
        (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
      stamp = static_cast<std::int64_t>(b.timestamp.tv_sec) * 1000000000LL +
              static_cast<std::int64_t>(b.timestamp.tv_usec) * 1000LL;
      if ((b.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) == V4L2_BUF_FLAG_TSTAMP_SRC_EOF)
        stamp -= frame_interval_ns_;  // end of frame: exposure started about a frame earlier
    } else if (frame_interval_ns_ > 0) {
      stamp = dequeued - frame_interval_ns_;
    }
    cv::Mat image;
    bool keep = true;
    if ((b.flags & V4L2_BUF_FLAG_ERROR) || !Convert(buffers_[b.index], b.bytesused, &image)) {
      ++dropped_corrupt_;
      keep = false;
    } else if (stamp < not_before_ns) {
      ++dropped_stale_;
      keep = false;
    }
    if (Xioctl(VIDIOC_QBUF, &b) < 0) return Errno("VIDIOC_QBUF");
    if (!keep) {
      if (MonotonicNowNs() >= deadline) {
        std::ostringstream s;
        s << "no usable frame within " << timeout_s << " s (dropped " << dropped_stale_ - stale0
          << " older than requested, " << dropped_corrupt_ - corrupt0 << " corrupt)";
        return Fail(s.str());
      }
      continue;
    }
    *frame = CameraFrame();
    frame->image = image;
    frame->stamp_ns = stamp;
    frame->sequence = b.sequence;
    return Status::Ok();
  }
}

void V4l2Camera::Close() {
  if (fd_ < 0) return;
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    Xioctl(VIDIOC_STREAMOFF, &type);  // fails harmlessly on a vanished device
    streaming_ = false;
  }
  for (const Buffer& b : buffers_) sys_->Munmap(b.data, b.length);
  if (!buffers_.empty()) {
    v4l2_requestbuffers req{};
    req.count = 0;
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    Xioctl(VIDIOC_REQBUFS, &req);
  }
  buffers_.clear();
  sys_->Close(fd_);
  fd_ = -1;
}

}  // namespace

bool V4l2Options::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (device.empty()) return fail("camera.device is empty");
  if (pixel_format != "auto" && FourccFromText(pixel_format) == 0)
    return fail("camera.pixel_format must be auto, GREY, YUYV or MJPG, got '" + pixel_format + "'");
  if (!(fps >= 0.0) || fps > 1000.0) return fail("camera.fps must be in [0, 1000]");
  if (buffers < 2 || buffers > 32) return fail("camera.buffers must be in [2, 32]");
  std::string why;
  if (!calibration.IsValid(&why)) return fail("camera intrinsics: " + why);
  return true;
}

std::shared_ptr<V4l2Syscalls> LinuxV4l2Syscalls() {
  return std::make_shared<LinuxSyscalls>();
}

std::unique_ptr<Camera> MakeV4l2Camera(const V4l2Options& options,
                                       std::shared_ptr<V4l2Syscalls> sys) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("camera " + options.device + ": " + why);
  if (!sys) throw std::invalid_argument("camera " + options.device + ": no system-call layer");
  return std::make_unique<V4l2Camera>(options, std::move(sys));
}

}  // namespace armeye
