#include "armeye/drivers/can_virtual.hpp"

#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

namespace armeye {
namespace {

std::string Errno(const std::string& what) {
  return what + ": " + std::strerror(errno);
}

bool MakeAddress(const std::string& path, sockaddr_un* addr, std::string* error) {
  std::memset(addr, 0, sizeof *addr);
  addr->sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof addr->sun_path) {
    *error = "virtual CAN socket path '" + path + "' is empty or longer than " +
             std::to_string(sizeof addr->sun_path - 1) + " characters";
    return false;
  }
  std::memcpy(addr->sun_path, path.c_str(), path.size() + 1);
  return true;
}

}  // namespace

Status VirtualCanHub::Start(const std::string& path, std::unique_ptr<VirtualCanHub>* hub) {
  sockaddr_un addr;
  std::string error;
  if (!MakeAddress(path, &addr, &error)) return Status::Error(error);
  const int fd = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return Status::Error(Errno("virtual CAN hub " + path + ": socket(AF_UNIX)"));
  struct stat st;
  if (lstat(path.c_str(), &st) == 0 && S_ISSOCK(st.st_mode)) unlink(path.c_str());  // stale
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    const Status s = Status::Error(Errno("virtual CAN hub " + path + ": bind"));
    close(fd);
    return s;
  }
  if (listen(fd, 16) != 0) {
    const Status s = Status::Error(Errno("virtual CAN hub " + path + ": listen"));
    close(fd);
    unlink(path.c_str());
    return s;
  }
  const int wake = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake < 0) {
    const Status s = Status::Error(Errno("virtual CAN hub " + path + ": eventfd"));
    close(fd);
    unlink(path.c_str());
    return s;
  }
  hub->reset(new VirtualCanHub(path, fd, wake));
  return Status::Ok();
}

VirtualCanHub::VirtualCanHub(std::string path, int listen_fd, int wake_fd)
    : path_(std::move(path)), listen_fd_(listen_fd), wake_fd_(wake_fd) {
  thread_ = std::thread([this] { Run(); });
}

VirtualCanHub::~VirtualCanHub() {
  const std::uint64_t one = 1;
  if (write(wake_fd_, &one, sizeof one) < 0) {
    // The relay thread also exits when the listen socket is closed below.
  }
  if (thread_.joinable()) thread_.join();
  close(listen_fd_);
  close(wake_fd_);
  unlink(path_.c_str());
}

bool VirtualCanHub::SetRealtimePriority(int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  return thread_.joinable() && pthread_setschedparam(thread_.native_handle(), SCHED_FIFO, &sp) == 0;
}

void VirtualCanHub::Run() {
  std::vector<int> members;
  std::vector<pollfd> fds;
  std::uint8_t buf[64];
  for (;;) {
    fds.clear();
    fds.push_back({wake_fd_, POLLIN, 0});
    fds.push_back({listen_fd_, POLLIN, 0});
    for (int m : members) fds.push_back({m, POLLIN, 0});
    if (poll(fds.data(), fds.size(), -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    if (fds[0].revents) break;
    if (fds[1].revents & POLLIN) {
      const int m = accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
      if (m >= 0) members.push_back(m);
    }
    std::vector<int> gone;
    for (std::size_t i = 2; i < fds.size(); ++i) {
      if (fds[i].revents == 0) continue;
      const int from = fds[i].fd;
      if (fds[i].revents & (POLLHUP | POLLERR)) {
        if (!(fds[i].revents & POLLIN)) {
          gone.push_back(from);
          continue;
        }
      }
      // Drain every queued frame of this member.
      for (;;) {
        const ssize_t n = recv(from, buf, sizeof buf, MSG_DONTWAIT);
        if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
          gone.push_back(from);
          break;
        }
        if (n < 0) break;
        can::Frame frame;
        if (!can::DecodeWire(buf, static_cast<std::size_t>(n), &frame, nullptr)) {
          ++dropped_;
          continue;
        }
        for (int to : members) {
          if (to == from) continue;
          if (send(to, buf, can::kWireSize, MSG_DONTWAIT | MSG_NOSIGNAL) !=
              static_cast<ssize_t>(can::kWireSize)) {
            ++dropped_;
          }
        }
        ++relayed_;
      }
    }
    for (int g : gone) {
      close(g);
      std::erase(members, g);
    }
    members_ = static_cast<int>(members.size());
  }
  for (int m : members) close(m);
  members_ = 0;
}

Status VirtualCanBus::Connect(const std::string& path, std::unique_ptr<VirtualCanBus>* bus) {
  const std::string name = "virtual:" + path;
  sockaddr_un addr;
  std::string error;
  if (!MakeAddress(path, &addr, &error)) return Status::Error(name + ": " + error);
  const int fd = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  if (fd < 0) return Status::Error(Errno(name + ": socket(AF_UNIX)"));
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    const Status s = Status::Error(
        Errno(name + ": connect (is the virtual bus hub, `armeye sim drives`, running?)"));
    close(fd);
    return s;
  }
  bus->reset(new VirtualCanBus(name, fd));
  return Status::Ok();
}

VirtualCanBus::~VirtualCanBus() {
  close(fd_);
}

Status VirtualCanBus::Send(const can::Frame& frame) {
  std::string error;
  if (!frame.IsValid(&error)) return Status::Error(name_ + ": send: " + error);
  if (!frame.error) {
    std::lock_guard<std::mutex> lock(error_mu_);
    if (errors_.bus_off)
      return Status::Error(name_ + ": send " + can::ToString(frame) + ": bus-off");
  }
  const can::WireFrame w = can::EncodeWire(frame);
  const ssize_t n = send(fd_, w.data(), w.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n != static_cast<ssize_t>(w.size())) {
    if (n < 0 && (errno == EPIPE || errno == ECONNRESET)) link_down_ = true;
    return Status::Error(Errno(name_ + ": send " + can::ToString(frame)));
  }
  ++tx_;
  return Status::Ok();
}

Status VirtualCanBus::Receive(can::Frame* frame, std::int64_t* stamp_ns, bool* received,
                              int timeout_us) {
  *received = false;
  pollfd p{fd_, POLLIN, 0};
  timespec ts{timeout_us / 1000000, (timeout_us % 1000000) * 1000L};
  const int r = ppoll(&p, 1, &ts, nullptr);
  if (r < 0) {
    if (errno == EINTR) return Status::Ok();
    return Status::Error(Errno(name_ + ": poll"));
  }
  if (r == 0) return Status::Ok();
  std::uint8_t buf[64];
  const ssize_t n = recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
  if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
    link_down_ = true;
    return Status::Error(name_ + ": the virtual bus hub closed the connection");
  }
  if (n < 0) return Status::Ok();
  std::string error;
  if (!can::DecodeWire(buf, static_cast<std::size_t>(n), frame, &error)) {
    return Status::Error(name_ + ": " + error);
  }
  *stamp_ns = MonotonicNowNs();
  *received = true;
  if (frame->error) {
    std::lock_guard<std::mutex> lock(error_mu_);
    errors_.Apply(*frame);
  } else {
    ++rx_;
  }
  return Status::Ok();
}

CanHealth VirtualCanBus::health() const {
  CanHealth h;
  {
    std::lock_guard<std::mutex> lock(error_mu_);
    h = errors_;
  }
  h.rx_frames = rx_;
  h.tx_frames = tx_;
  if (link_down_) {
    h.bus_off = true;
    h.last_error = "virtual bus hub gone";
  }
  return h;
}

}  // namespace armeye
