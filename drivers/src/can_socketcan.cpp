#include "armeye/drivers/can_socketcan.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstring>
#include <ctime>

#ifndef PF_CAN
#define PF_CAN 29
#endif
#ifndef AF_CAN
#define AF_CAN PF_CAN
#endif

namespace armeye {
namespace {

static_assert(sizeof(struct can_frame) == can::kWireSize);
static_assert(std::endian::native == std::endian::little,
              "can::EncodeWire writes can_id little-endian, as struct can_frame on this host");

class KernelApi final : public SocketCanApi {
 public:
  int Socket(int domain, int type, int protocol) override {
    return socket(domain, type | SOCK_CLOEXEC, protocol);
  }
  int InterfaceIndex(int fd, const std::string& name) override {
    ifreq ifr;
    std::memset(&ifr, 0, sizeof ifr);
    if (name.size() >= IFNAMSIZ) {
      errno = ENAMETOOLONG;
      return -1;
    }
    std::memcpy(ifr.ifr_name, name.c_str(), name.size() + 1);
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) return -1;
    return ifr.ifr_ifindex;
  }
  int SetSockOpt(int fd, int level, int name, const void* value, unsigned size) override {
    return setsockopt(fd, level, name, value, size);
  }
  int BindCan(int fd, int ifindex) override {
    sockaddr_can addr;
    std::memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifindex;
    return bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  }
  int Poll(int fd, int timeout_us) override {
    pollfd p{fd, POLLIN, 0};
    timespec ts{timeout_us / 1000000, (timeout_us % 1000000) * 1000L};
    return ppoll(&p, 1, &ts, nullptr);
  }
  long Receive(int fd, void* frame16, std::int64_t* stamp) override {
    iovec iov{frame16, can::kWireSize};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
    msghdr msg;
    std::memset(&msg, 0, sizeof msg);
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const long n = recvmsg(fd, &msg, MSG_DONTWAIT);
    *stamp = 0;
    if (n < 0) return n;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMPNS) {
        timespec ts;
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        *stamp = std::int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
      }
    }
    return n;
  }
  long Send(int fd, const void* frame16) override {
    return send(fd, frame16, can::kWireSize, MSG_DONTWAIT | MSG_NOSIGNAL);
  }
  int Close(int fd) override { return close(fd); }
};

std::string Errno(const std::string& what) {
  return what + ": " + std::strerror(errno);
}

std::int64_t RealtimeToMonotonic(std::int64_t realtime_ns) {
  timespec r, m;
  clock_gettime(CLOCK_REALTIME, &r);
  clock_gettime(CLOCK_MONOTONIC, &m);
  const std::int64_t offset =
      (std::int64_t(m.tv_sec) - r.tv_sec) * 1000000000LL + (std::int64_t(m.tv_nsec) - r.tv_nsec);
  return realtime_ns + offset;
}

}  // namespace

std::shared_ptr<SocketCanApi> KernelSocketCanApi() {
  return std::make_shared<KernelApi>();
}

bool SocketCanOptions::IsValid(std::string* error) const {
  for (std::size_t i = 0; i < filters.size(); ++i) {
    const std::uint32_t limit = filters[i].extended ? CAN_EFF_MASK : CAN_SFF_MASK;
    if ((filters[i].id & ~limit) || (filters[i].mask & ~limit)) {
      if (error)
        *error = "can filter " + std::to_string(i) + ": id or mask wider than the frame format";
      return false;
    }
  }
  if (error_mask & ~CAN_ERR_MASK) {
    if (error) *error = "can error_mask has bits outside CAN_ERR_MASK";
    return false;
  }
  return true;
}

Status SocketCanBus::Open(const std::string& interface, const SocketCanOptions& options,
                          std::shared_ptr<SocketCanApi> api, std::unique_ptr<SocketCanBus>* bus) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(interface + ": " + error);
  if (!api) api = KernelSocketCanApi();
  const int fd = api->Socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return Status::Error(Errno(interface + ": socket(PF_CAN, SOCK_RAW, CAN_RAW)"));
  auto fail = [&](const std::string& call) {
    const Status s = Status::Error(Errno(interface + ": " + call));
    api->Close(fd);
    return s;
  };
  const int ifindex = api->InterfaceIndex(fd, interface);
  if (ifindex < 0) return fail("ioctl(SIOCGIFINDEX)");
  std::vector<can_filter> filters;
  for (const CanIdFilter& f : options.filters) {
    can_filter k;
    k.can_id = f.id | (f.extended ? CAN_EFF_FLAG : 0);
    // Match the EFF and RTR flags too, so an 11-bit filter never matches 29-bit frames.
    k.can_mask = f.mask | CAN_EFF_FLAG | CAN_RTR_FLAG;
    filters.push_back(k);
  }
  if (!filters.empty() &&
      api->SetSockOpt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                      static_cast<unsigned>(filters.size() * sizeof(can_filter))) < 0) {
    return fail("setsockopt(CAN_RAW_FILTER)");
  }
  const can_err_mask_t err_mask = options.error_mask;
  if (api->SetSockOpt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0) {
    return fail("setsockopt(CAN_RAW_ERR_FILTER)");
  }
  const int off = 0;
  if (api->SetSockOpt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &off, sizeof off) < 0) {
    return fail("setsockopt(CAN_RAW_RECV_OWN_MSGS)");
  }
  if (options.timestamps) {
    const int on = 1;
    if (api->SetSockOpt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) < 0) {
      return fail("setsockopt(SO_TIMESTAMPNS)");
    }
  }
  if (api->BindCan(fd, ifindex) < 0) return fail("bind");
  bus->reset(new SocketCanBus(interface, fd, std::move(api)));
  return Status::Ok();
}

SocketCanBus::~SocketCanBus() {
  api_->Close(fd_);
}

Status SocketCanBus::Send(const can::Frame& frame) {
  std::string error;
  if (!frame.IsValid(&error)) return Status::Error(name_ + ": send: " + error);
  if (health_.bus_off) return Status::Error(name_ + ": send " + can::ToString(frame) + ": bus-off");
  const can::WireFrame w = can::EncodeWire(frame);
  const long n = api_->Send(fd_, w.data());
  if (n != static_cast<long>(w.size())) {
    // ENOBUFS: the interface queue is full (no ACK, unplugged bus): report, never block.
    return Status::Error(n < 0 ? Errno(name_ + ": send " + can::ToString(frame))
                               : name_ + ": short send of " + can::ToString(frame));
  }
  ++health_.tx_frames;
  return Status::Ok();
}

Status SocketCanBus::Receive(can::Frame* frame, std::int64_t* stamp_ns, bool* received,
                             int timeout_us) {
  *received = false;
  const int r = api_->Poll(fd_, timeout_us);
  if (r < 0) return errno == EINTR ? Status::Ok() : Status::Error(Errno(name_ + ": poll"));
  if (r == 0) return Status::Ok();
  std::uint8_t buf[can::kWireSize];
  std::int64_t realtime = 0;
  const long n = api_->Receive(fd_, buf, &realtime);
  if (n < 0) {
    if (errno == EAGAIN || errno == EINTR) return Status::Ok();
    if (errno == ENETDOWN) health_.bus_off = true;
    return Status::Error(Errno(name_ + ": recvmsg"));
  }
  std::string error;
  if (!can::DecodeWire(buf, static_cast<std::size_t>(n), frame, &error)) {
    return Status::Error(name_ + ": " + error);
  }
  *stamp_ns = realtime != 0 ? RealtimeToMonotonic(realtime) : MonotonicNowNs();
  *received = true;
  if (frame->error) {
    health_.Apply(*frame);
  } else {
    ++health_.rx_frames;
  }
  return Status::Ok();
}

}  // namespace armeye
