// A V4L2 capture camera (USB UVC, FireWire-over-V4L2, CSI) with memory-mapped streaming.
//
// Open: QUERYCAP (capture + streaming), ENUM_FMT and S_FMT (GREY, YUYV or MJPEG, converted to
// 8-bit gray), S_PARM frame rate, REQBUFS/QUERYBUF/mmap, QBUF, STREAMON. Grab: poll with a
// timeout, DQBUF, drop frames exposed before the requested time or flagged corrupt, convert,
// QBUF. Buffer timestamps are used when the driver says they are CLOCK_MONOTONIC (start of
// exposure, or end of frame minus one frame interval); otherwise the dequeue time is used.
// A device that disappears (ENODEV, unplugged cable) makes every later call fail with a line
// that says so.
//
// Every system call goes through V4l2Syscalls, a seam of five calls, so that tests drive the
// driver with a fake device (timeouts, vanishing device, odd strides, corrupt frames).
#pragma once

#include <sys/types.h>
#include <cstddef>
#include <memory>
#include <string>

#include "armeye/drivers/camera.hpp"

namespace armeye {

/// The system calls the driver makes; each returns as the libc call does (-1 and errno).
class V4l2Syscalls {
 public:
  virtual ~V4l2Syscalls() = default;
  virtual int Open(const char* path, int flags) = 0;
  virtual int Close(int fd) = 0;
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* Mmap(std::size_t length, int prot, int flags, int fd, off_t offset) = 0;
  virtual int Munmap(void* addr, std::size_t length) = 0;
  /// poll() on one descriptor; *revents receives the returned events.
  virtual int Poll(int fd, short events, int timeout_ms, short* revents) = 0;
};

/// The real calls (open(2), ioctl(2), mmap(2), poll(2), close(2)).
std::shared_ptr<V4l2Syscalls> LinuxV4l2Syscalls();

struct V4l2Options {
  std::string device = "/dev/video0";
  /// "auto" (GREY, then YUYV, then MJPG: the first the device offers), "GREY", "YUYV", "MJPG".
  std::string pixel_format = "auto";
  double fps = 0.0;           ///< 0 = the driver's default
  int buffers = 4;            ///< mmap buffers requested (the driver may give more; at least 2)
  PinholeCamera calibration;  ///< intrinsics; its width and height are the requested size

  bool IsValid(std::string* error) const;
};

/// A V4L2 camera. Throws std::invalid_argument for invalid options; device errors are Status.
std::unique_ptr<Camera> MakeV4l2Camera(const V4l2Options& options,
                                       std::shared_ptr<V4l2Syscalls> sys = LinuxV4l2Syscalls());

}  // namespace armeye
