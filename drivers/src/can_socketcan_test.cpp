#include "armeye/drivers/can_socketcan.hpp"

#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <sys/socket.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <map>

namespace armeye {
namespace {

/// Records the set-up calls and replays queued frames, as the kernel would.
class FakeCanApi final : public SocketCanApi {
 public:
  int socket_errno = 0;
  int ifindex = 7;
  std::map<int, std::vector<std::uint8_t>> options;  ///< optname -> bytes (SOL_CAN_RAW, SOL_SOCKET)
  int bound_ifindex = -1;
  std::deque<std::pair<can_frame, std::int64_t>> rx;
  std::vector<can_frame> tx;
  int send_errno = 0;
  bool closed = false;

  int Socket(int domain, int type, int protocol) override {
    if (socket_errno) {
      errno = socket_errno;
      return -1;
    }
    EXPECT_EQ(domain, PF_CAN);
    EXPECT_EQ(type, SOCK_RAW);
    EXPECT_EQ(protocol, CAN_RAW);
    return 42;
  }
  int InterfaceIndex(int, const std::string& name) override {
    if (name != "can0") {
      errno = ENODEV;
      return -1;
    }
    return ifindex;
  }
  int SetSockOpt(int, int level, int name, const void* value, unsigned size) override {
    const auto* p = static_cast<const std::uint8_t*>(value);
    options[level == SOL_SOCKET ? 1000 + name : name] = std::vector<std::uint8_t>(p, p + size);
    return 0;
  }
  int BindCan(int, int index) override {
    bound_ifindex = index;
    return 0;
  }
  int Poll(int, int) override { return rx.empty() ? 0 : 1; }
  long Receive(int, void* frame16, std::int64_t* stamp) override {
    if (rx.empty()) {
      errno = EAGAIN;
      return -1;
    }
    std::memcpy(frame16, &rx.front().first, sizeof(can_frame));
    *stamp = rx.front().second;
    rx.pop_front();
    return sizeof(can_frame);
  }
  long Send(int, const void* frame16) override {
    if (send_errno) {
      errno = send_errno;
      return -1;
    }
    can_frame f;
    std::memcpy(&f, frame16, sizeof f);
    tx.push_back(f);
    return sizeof f;
  }
  int Close(int) override {
    closed = true;
    return 0;
  }
};

TEST(SocketCan, ReportsAMissingAddressFamilyNamingTheInterfaceAndCall) {
  auto api = std::make_shared<FakeCanApi>();
  api->socket_errno = EAFNOSUPPORT;
  std::unique_ptr<SocketCanBus> bus;
  const Status s = SocketCanBus::Open("can0", {}, api, &bus);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(),
            std::string("can0: socket(PF_CAN, SOCK_RAW, CAN_RAW): ") + std::strerror(EAFNOSUPPORT));
}

TEST(SocketCan, OpeningTheRealKernelFailsCleanlyOrSucceeds) {
  // This CI kernel has no AF_CAN: the real system call must give a clear line, not a crash.
  std::unique_ptr<CanBus> bus;
  const Status s = OpenCanBus("can0", &bus);
  if (!s.ok()) {
    EXPECT_EQ(s.message().rfind("can0: ", 0), 0u) << s.message();
    EXPECT_TRUE(s.message().find("socket(PF_CAN") != std::string::npos ||
                s.message().find("SIOCGIFINDEX") != std::string::npos)
        << s.message();
  }
}

TEST(SocketCan, NamesAnUnknownInterface) {
  auto api = std::make_shared<FakeCanApi>();
  std::unique_ptr<SocketCanBus> bus;
  const Status s = SocketCanBus::Open("can9", {}, api, &bus);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("can9: ioctl(SIOCGIFINDEX)"), std::string::npos) << s.message();
  EXPECT_TRUE(api->closed);
}

TEST(SocketCan, SetsFiltersErrorMaskTimestampsAndBindsTheInterface) {
  auto api = std::make_shared<FakeCanApi>();
  SocketCanOptions o;
  o.filters = {{0x180, 0x780, false}, {0x18FF0000, 0x1FFF0000, true}};
  o.error_mask = CAN_ERR_BUSOFF | CAN_ERR_CRTL;
  std::unique_ptr<SocketCanBus> bus;
  ASSERT_TRUE(SocketCanBus::Open("can0", o, api, &bus).ok());
  EXPECT_EQ(api->bound_ifindex, 7);
  ASSERT_EQ(api->options[CAN_RAW_FILTER].size(), 2 * sizeof(can_filter));
  can_filter f[2];
  std::memcpy(f, api->options[CAN_RAW_FILTER].data(), sizeof f);
  EXPECT_EQ(f[0].can_id, 0x180u);
  EXPECT_EQ(f[0].can_mask, 0x780u | CAN_EFF_FLAG | CAN_RTR_FLAG);
  EXPECT_EQ(f[1].can_id, 0x18FF0000u | CAN_EFF_FLAG);
  EXPECT_EQ(f[1].can_mask, 0x1FFF0000u | CAN_EFF_FLAG | CAN_RTR_FLAG);
  can_err_mask_t mask = 0;
  std::memcpy(&mask, api->options[CAN_RAW_ERR_FILTER].data(), sizeof mask);
  EXPECT_EQ(mask, CAN_ERR_BUSOFF | CAN_ERR_CRTL);
  EXPECT_EQ(api->options.count(1000 + SO_TIMESTAMPNS), 1u);
  EXPECT_EQ(api->options.count(CAN_RAW_RECV_OWN_MSGS), 1u);
}

TEST(SocketCan, RejectsFiltersWiderThanTheFrameFormat) {
  auto api = std::make_shared<FakeCanApi>();
  SocketCanOptions o;
  o.filters = {{0x800, 0x7FF, false}};
  std::unique_ptr<SocketCanBus> bus;
  const Status s = SocketCanBus::Open("can0", o, api, &bus);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("can0: can filter 0"), std::string::npos) << s.message();
}

TEST(SocketCan, SendsStructCanFrameBytes) {
  auto api = std::make_shared<FakeCanApi>();
  std::unique_ptr<SocketCanBus> bus;
  ASSERT_TRUE(SocketCanBus::Open("can0", {}, api, &bus).ok());
  can::Frame f;
  f.id = 0x601;
  f.dlc = 8;
  f.data = {0x40, 0x41, 0x60, 0, 0, 0, 0, 0};
  ASSERT_TRUE(bus->Send(f).ok());
  ASSERT_EQ(api->tx.size(), 1u);
  EXPECT_EQ(api->tx[0].can_id, 0x601u);
  EXPECT_EQ(api->tx[0].len, 8);
  EXPECT_EQ(api->tx[0].data[1], 0x41);
  api->send_errno = ENOBUFS;
  const Status s = bus->Send(f);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("can0: send 601#4041600000000000"), std::string::npos) << s.message();
}

TEST(SocketCan, DecodesBusOffAndErrorPassiveFramesIntoHealth) {
  auto api = std::make_shared<FakeCanApi>();
  std::unique_ptr<SocketCanBus> bus;
  ASSERT_TRUE(SocketCanBus::Open("can0", {}, api, &bus).ok());
  can_frame passive{};
  passive.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL;
  passive.len = CAN_ERR_DLC;
  passive.data[1] = CAN_ERR_CRTL_RX_PASSIVE;
  passive.data[7] = 128;
  can_frame off{};
  off.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  off.len = CAN_ERR_DLC;
  api->rx.push_back({passive, 0});
  api->rx.push_back({off, 0});
  can::Frame f;
  std::int64_t stamp = 0;
  bool got = false;
  ASSERT_TRUE(bus->Receive(&f, &stamp, &got, 1000).ok());
  ASSERT_TRUE(got);
  EXPECT_TRUE(f.error);
  EXPECT_TRUE(bus->health().error_passive);
  EXPECT_FALSE(bus->health().bus_off);
  EXPECT_NE(bus->health().last_error.find("rx error-passive"), std::string::npos);
  ASSERT_TRUE(bus->Receive(&f, &stamp, &got, 1000).ok());
  EXPECT_TRUE(bus->health().bus_off);
  EXPECT_EQ(bus->health().error_frames, 2u);
  const Status s = bus->Send(can::Frame{});
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("bus-off"), std::string::npos) << s.message();
}

TEST(SocketCan, ConvertsKernelTimestampsToTheMonotonicClock) {
  auto api = std::make_shared<FakeCanApi>();
  std::unique_ptr<SocketCanBus> bus;
  ASSERT_TRUE(SocketCanBus::Open("can0", {}, api, &bus).ok());
  timespec real;
  clock_gettime(CLOCK_REALTIME, &real);
  const std::int64_t real_ns = std::int64_t(real.tv_sec) * 1000000000LL + real.tv_nsec;
  can_frame fr{};
  fr.can_id = 0x181;
  fr.len = 6;
  api->rx.push_back({fr, real_ns - 5'000'000});  // received 5 ms ago
  can::Frame f;
  std::int64_t stamp = 0;
  bool got = false;
  ASSERT_TRUE(bus->Receive(&f, &stamp, &got, 1000).ok());
  ASSERT_TRUE(got);
  const std::int64_t age = MonotonicNowNs() - stamp;
  EXPECT_GT(age, 4'000'000);
  EXPECT_LT(age, 50'000'000);
  EXPECT_EQ(f.id, 0x181u);
  ASSERT_TRUE(bus->Receive(&f, &stamp, &got, 1000).ok());
  EXPECT_FALSE(got);  // nothing queued: a timeout, not an error
}

}  // namespace
}  // namespace armeye
