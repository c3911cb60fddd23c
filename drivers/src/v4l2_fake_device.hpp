// A fake V4L2 capture device behind the V4l2Syscalls seam, for tests: it answers the ioctls a
// capture driver makes, owns the "mmap" buffers, and lets the test deliver frames (any bytes,
// any timestamp, error flag), unplug the device (ENODEV) or starve it (poll timeout).
// Test-only, header-only.
#pragma once

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <deque>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "armeye/drivers/v4l2.hpp"

namespace armeye::testing {

class FakeV4l2Device : public V4l2Syscalls {
 public:
  struct Config {
    std::string path = "/dev/video7";
    std::vector<std::uint32_t> formats = {V4L2_PIX_FMT_GREY};
    bool streaming = true;
    std::uint32_t row_padding = 0;  ///< bytesperline = width * bpp + padding
    int give_width = 0;             ///< > 0: S_FMT answers with this width instead
    std::uint32_t max_buffers = 8;
    bool monotonic_stamps = true;
    bool end_of_frame_stamps = false;
    std::uint32_t fps = 30;
  };

  explicit FakeV4l2Device(Config c) : c_(std::move(c)) {}

  // --- test controls ---
  /// Puts bytes into the oldest queued buffer and marks it done. False when no buffer is queued
  /// (the frame is lost, as with a real device).
  bool Deliver(const std::vector<std::uint8_t>& bytes, std::int64_t stamp_ns, bool error = false) {
    if (queued_.empty()) return false;
    const std::uint32_t i = queued_.front();
    queued_.pop_front();
    Buf& b = bufs_[i];
    const std::size_t n = std::min(bytes.size(), b.mem.size());
    if (n > 0) std::memcpy(b.mem.data(), bytes.data(), n);
    b.bytesused = static_cast<std::uint32_t>(n);
    b.stamp_ns = stamp_ns;
    b.error = error;
    b.sequence = sequence_++;
    done_.push_back(i);
    return true;
  }
  void Unplug() { unplugged_ = true; }
  /// Called when the driver polls with nothing done: a chance to deliver (a streaming camera).
  std::function<void()> on_idle_poll;

  std::uint32_t width() const { return width_; }
  std::uint32_t height() const { return height_; }
  std::uint32_t bytesperline() const { return bytesperline_; }
  std::uint32_t pixelformat() const { return pixfmt_; }
  int open_fds() const { return open_fds_; }
  int mapped() const { return mapped_; }
  bool streaming() const { return streamon_; }
  std::size_t queued() const { return queued_.size(); }
  int last_poll_timeout_ms() const { return last_poll_timeout_ms_; }

  /// Frame bytes in the negotiated layout from an 8-bit gray image.
  std::vector<std::uint8_t> Encode(const cv::Mat& gray) const {
    std::vector<std::uint8_t> out;
    if (pixfmt_ == V4L2_PIX_FMT_MJPEG) {
      cv::imencode(".jpg", gray, out, {cv::IMWRITE_JPEG_QUALITY, 100});
      return out;
    }
    const std::uint32_t bpp = pixfmt_ == V4L2_PIX_FMT_YUYV ? 2 : 1;
    out.assign(static_cast<std::size_t>(bytesperline_) * height_, 0xEE);
    for (int r = 0; r < gray.rows; ++r)
      for (int c = 0; c < gray.cols; ++c) {
        std::uint8_t* p = &out[static_cast<std::size_t>(r) * bytesperline_ + bpp * c];
        p[0] = gray.at<std::uint8_t>(r, c);
        if (bpp == 2) p[1] = (c % 2) ? 90 : 200;  // V / U samples, not luma
      }
    return out;
  }

  // --- V4l2Syscalls ---
  int Open(const char* path, int) override {
    if (unplugged_ || c_.path != path) return Err(ENOENT);
    ++open_fds_;
    return kFd;
  }
  int Close(int fd) override {
    if (fd != kFd || open_fds_ == 0) return Err(EBADF);
    --open_fds_;
    return 0;
  }
  int Ioctl(int fd, unsigned long request, void* arg) override {
    if (fd != kFd || open_fds_ == 0) return Err(EBADF);
    if (unplugged_) return Err(ENODEV);
    switch (request) {
      case VIDIOC_QUERYCAP: {
        auto* cap = static_cast<v4l2_capability*>(arg);
        *cap = {};
        std::strcpy(reinterpret_cast<char*>(cap->driver), "fake");
        std::strcpy(reinterpret_cast<char*>(cap->card), "Fake Camera");
        cap->device_caps = V4L2_CAP_VIDEO_CAPTURE | (c_.streaming ? V4L2_CAP_STREAMING : 0);
        cap->capabilities = cap->device_caps | V4L2_CAP_DEVICE_CAPS;
        return 0;
      }
      case VIDIOC_ENUM_FMT: {
        auto* d = static_cast<v4l2_fmtdesc*>(arg);
        if (d->index >= c_.formats.size()) return Err(EINVAL);
        d->pixelformat = c_.formats[d->index];
        return 0;
      }
      case VIDIOC_S_FMT: {
        if (streamon_) return Err(EBUSY);
        auto* f = static_cast<v4l2_format*>(arg);
        bool known = false;
        for (std::uint32_t x : c_.formats) known |= x == f->fmt.pix.pixelformat;
        if (!known) f->fmt.pix.pixelformat = c_.formats.front();
        if (c_.give_width > 0) f->fmt.pix.width = static_cast<std::uint32_t>(c_.give_width);
        pixfmt_ = f->fmt.pix.pixelformat;
        width_ = f->fmt.pix.width;
        height_ = f->fmt.pix.height;
        const std::uint32_t bpp = pixfmt_ == V4L2_PIX_FMT_YUYV ? 2 : 1;
        bytesperline_ = pixfmt_ == V4L2_PIX_FMT_MJPEG ? 0 : width_ * bpp + c_.row_padding;
        f->fmt.pix.bytesperline = bytesperline_;
        f->fmt.pix.sizeimage =
            pixfmt_ == V4L2_PIX_FMT_MJPEG ? width_ * height_ * 2 : bytesperline_ * height_;
        sizeimage_ = f->fmt.pix.sizeimage;
        return 0;
      }
      case VIDIOC_S_PARM: {
        auto* p = static_cast<v4l2_streamparm*>(arg);
        if (p->parm.capture.timeperframe.numerator > 0)
          c_.fps =
              p->parm.capture.timeperframe.denominator / p->parm.capture.timeperframe.numerator;
        return 0;
      }
      case VIDIOC_G_PARM: {
        auto* p = static_cast<v4l2_streamparm*>(arg);
        p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
        p->parm.capture.timeperframe.numerator = 1;
        p->parm.capture.timeperframe.denominator = c_.fps;
        return 0;
      }
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        if (r->memory != V4L2_MEMORY_MMAP) return Err(EINVAL);
        if (r->count > 0 && mapped_ > 0) return Err(EBUSY);
        r->count = std::min(r->count, c_.max_buffers);
        bufs_.assign(r->count, Buf{});
        for (Buf& b : bufs_) b.mem.assign(sizeimage_, 0);
        queued_.clear();
        done_.clear();
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= bufs_.size()) return Err(EINVAL);
        b->length = static_cast<std::uint32_t>(bufs_[b->index].mem.size());
        b->m.offset = b->index * kOffsetStep;
        return 0;
      }
      case VIDIOC_QBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= bufs_.size()) return Err(EINVAL);
        for (std::uint32_t q : queued_)
          if (q == b->index) return Err(EINVAL);
        queued_.push_back(b->index);
        return 0;
      }
      case VIDIOC_DQBUF: {
        if (!streamon_) return Err(EINVAL);
        if (done_.empty()) return Err(EAGAIN);
        auto* b = static_cast<v4l2_buffer*>(arg);
        const std::uint32_t i = done_.front();
        done_.pop_front();
        const Buf& x = bufs_[i];
        b->index = i;
        b->bytesused = x.bytesused;
        b->sequence = x.sequence;
        b->flags =
            (c_.monotonic_stamps ? V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC
                                 : V4L2_BUF_FLAG_TIMESTAMP_UNKNOWN) |
            (c_.end_of_frame_stamps ? V4L2_BUF_FLAG_TSTAMP_SRC_EOF : V4L2_BUF_FLAG_TSTAMP_SRC_SOE) |
            (x.error ? V4L2_BUF_FLAG_ERROR : 0);
        b->timestamp.tv_sec = static_cast<time_t>(x.stamp_ns / 1000000000LL);
        b->timestamp.tv_usec = static_cast<suseconds_t>((x.stamp_ns % 1000000000LL) / 1000);
        return 0;
      }
      case VIDIOC_STREAMON:
        if (bufs_.empty()) return Err(EINVAL);
        streamon_ = true;
        return 0;
      case VIDIOC_STREAMOFF:
        streamon_ = false;
        for (std::uint32_t i : done_) queued_.push_back(i);
        done_.clear();
        return 0;
      default:
        return Err(ENOTTY);
    }
  }
  void* Mmap(std::size_t length, int, int, int fd, off_t offset) override {
    if (fd != kFd || unplugged_) {
      errno = ENODEV;
      return MAP_FAILED;
    }
    const std::size_t i = static_cast<std::size_t>(offset) / kOffsetStep;
    if (i >= bufs_.size() || length > bufs_[i].mem.size()) {
      errno = EINVAL;
      return MAP_FAILED;
    }
    ++mapped_;
    return bufs_[i].mem.data();
  }
  int Munmap(void*, std::size_t) override {
    if (mapped_ == 0) return Err(EINVAL);
    --mapped_;
    return 0;
  }
  int Poll(int fd, short, int timeout_ms, short* revents) override {
    last_poll_timeout_ms_ = timeout_ms;
    *revents = 0;
    if (fd != kFd) {
      *revents = POLLNVAL;
      return 1;
    }
    if (unplugged_) {
      *revents = POLLERR | POLLHUP;
      return 1;
    }
    if (done_.empty() && on_idle_poll) on_idle_poll();
    if (done_.empty()) return 0;  // the timeout, without waiting it out
    *revents = POLLIN;
    return 1;
  }

 private:
  static constexpr int kFd = 42;
  static constexpr std::size_t kOffsetStep = 1 << 24;
  struct Buf {
    std::vector<std::uint8_t> mem;
    std::uint32_t bytesused = 0;
    std::int64_t stamp_ns = 0;
    std::uint32_t sequence = 0;
    bool error = false;
  };
  static int Err(int e) {
    errno = e;
    return -1;
  }

  Config c_;
  bool unplugged_ = false;
  int open_fds_ = 0, mapped_ = 0;
  bool streamon_ = false;
  std::uint32_t pixfmt_ = 0, width_ = 0, height_ = 0, bytesperline_ = 0, sizeimage_ = 0;
  std::vector<Buf> bufs_;
  std::deque<std::uint32_t> queued_, done_;
  std::uint32_t sequence_ = 0;
  int last_poll_timeout_ms_ = -2;
};

}  // namespace armeye::testing
