#include "armeye/drivers/can_bus.hpp"

#include <ctime>

#include "armeye/drivers/can_socketcan.hpp"
#include "armeye/drivers/can_virtual.hpp"

namespace armeye {

void CanHealth::Apply(const can::Frame& error_frame) {
  const can::ErrorFrameInfo e = can::DecodeErrorFrame(error_frame);
  ++error_frames;
  last_error = e.Describe();
  if (e.bus_off) bus_off = true;
  if (e.restarted || e.back_to_active) {
    bus_off = false;
    error_passive = false;
    error_warning = false;
  }
  if (e.error_passive()) error_passive = true;
  if (e.rx_warning || e.tx_warning) error_warning = true;
}

std::int64_t MonotonicNowNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

Status OpenCanBus(const std::string& interface, std::unique_ptr<CanBus>* bus) {
  static const std::string kVirtual = "virtual:";
  if (interface.rfind(kVirtual, 0) == 0) {
    std::unique_ptr<VirtualCanBus> v;
    Status s = VirtualCanBus::Connect(interface.substr(kVirtual.size()), &v);
    if (s) *bus = std::move(v);
    return s;
  }
  if (interface.empty()) return Status::Error("can.interface is empty");
  std::unique_ptr<SocketCanBus> sc;
  Status s = SocketCanBus::Open(interface, SocketCanOptions{}, nullptr, &sc);
  if (s) *bus = std::move(sc);
  return s;
}

}  // namespace armeye
