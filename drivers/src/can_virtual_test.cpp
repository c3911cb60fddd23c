#include "armeye/drivers/can_virtual.hpp"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <thread>

#include "joints_test_util.hpp"

namespace armeye {
namespace {

using testing::UniqueSocketPath;

can::Frame MakeFrame(std::uint32_t id, std::uint8_t b0) {
  can::Frame f;
  f.id = id;
  f.dlc = 2;
  f.data[0] = b0;
  f.data[1] = 0xA5;
  return f;
}

bool ReceiveWithin(CanBus& bus, int timeout_us, can::Frame* f) {
  std::int64_t stamp = 0;
  bool got = false;
  const Status s = bus.Receive(f, &stamp, &got, timeout_us);
  return s.ok() && got;
}

class VirtualCan : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = UniqueSocketPath("vcan");
    ASSERT_TRUE(VirtualCanHub::Start(path_, &hub_).ok());
  }
  std::unique_ptr<CanBus> Join() {
    std::unique_ptr<CanBus> b;
    const Status s = OpenCanBus("virtual:" + path_, &b);
    EXPECT_TRUE(s.ok()) << s.message();
    return b;
  }
  std::string path_;
  std::unique_ptr<VirtualCanHub> hub_;
};

TEST_F(VirtualCan, RelaysEveryFrameToEveryOtherMemberButNotTheSender) {
  auto a = Join(), b = Join(), c = Join();
  for (int i = 0; i < 50 && hub_->members() < 3; ++i) testing::SleepMs(1);
  ASSERT_TRUE(a->Send(MakeFrame(0x181, 7)).ok());
  can::Frame f;
  ASSERT_TRUE(ReceiveWithin(*b, 200000, &f));
  EXPECT_EQ(f, MakeFrame(0x181, 7));
  ASSERT_TRUE(ReceiveWithin(*c, 200000, &f));
  EXPECT_EQ(f, MakeFrame(0x181, 7));
  EXPECT_FALSE(ReceiveWithin(*a, 20000, &f));  // no loopback to the sender
  EXPECT_EQ(a->health().tx_frames, 1u);
  EXPECT_EQ(b->health().rx_frames, 1u);
}

TEST_F(VirtualCan, ErrorFramesSetBusOffUntilARestartIsAnnounced) {
  auto controller = Join(), node = Join();
  for (int i = 0; i < 50 && hub_->members() < 2; ++i) testing::SleepMs(1);
  can::Frame bus_off;
  bus_off.error = true;
  bus_off.id = 0x40;  // CAN_ERR_BUSOFF
  bus_off.dlc = 8;
  ASSERT_TRUE(controller->Send(bus_off).ok());
  can::Frame f;
  ASSERT_TRUE(ReceiveWithin(*node, 200000, &f));
  EXPECT_TRUE(f.error);
  EXPECT_TRUE(node->health().bus_off);
  EXPECT_EQ(node->health().error_frames, 1u);
  EXPECT_EQ(node->health().rx_frames, 0u);
  const Status refused = node->Send(MakeFrame(0x181, 1));
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("bus-off"), std::string::npos) << refused.message();
  can::Frame restarted = bus_off;
  restarted.id = 0x100;  // CAN_ERR_RESTARTED
  ASSERT_TRUE(controller->Send(restarted).ok());
  ASSERT_TRUE(ReceiveWithin(*node, 200000, &f));
  EXPECT_FALSE(node->health().bus_off);
  EXPECT_TRUE(node->Send(MakeFrame(0x181, 2)).ok());
}

TEST_F(VirtualCan, KeepsTheOrderOfFramesFromOneSender) {
  auto a = Join(), b = Join();
  for (int i = 0; i < 50 && hub_->members() < 2; ++i) testing::SleepMs(1);
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(a->Send(MakeFrame(0x200 + (i % 8), i)).ok());
  for (int i = 0; i < 100; ++i) {
    can::Frame f;
    ASSERT_TRUE(ReceiveWithin(*b, 200000, &f)) << i;
    EXPECT_EQ(f.data[0], i);
  }
}

TEST_F(VirtualCan, RelaysBetweenThreadsConcurrently) {
  auto a = Join(), b = Join();
  for (int i = 0; i < 50 && hub_->members() < 2; ++i) testing::SleepMs(1);
  std::thread t([&] {
    for (int i = 0; i < 200; ++i) a->Send(MakeFrame(0x100, static_cast<std::uint8_t>(i)));
  });
  int received = 0;
  can::Frame f;
  while (received < 200 && ReceiveWithin(*b, 200000, &f)) ++received;
  t.join();
  EXPECT_EQ(received, 200);
}

TEST_F(VirtualCan, RelaysBetweenProcesses) {
  auto a = Join();
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // The child joins the same bus and answers every frame with id + 1.
    std::unique_ptr<VirtualCanBus> b;
    if (!VirtualCanBus::Connect(path_, &b).ok()) _exit(2);
    for (int i = 0; i < 3; ++i) {
      can::Frame f;
      std::int64_t stamp;
      bool got = false;
      if (!b->Receive(&f, &stamp, &got, 2000000).ok() || !got) _exit(3);
      f.id += 1;
      if (!b->Send(f).ok()) _exit(4);
    }
    _exit(0);
  }
  for (int i = 0; i < 500 && hub_->members() < 2; ++i) testing::SleepMs(1);
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(a->Send(MakeFrame(0x600 + i * 2, i)).ok());
    can::Frame f;
    ASSERT_TRUE(ReceiveWithin(*a, 2000000, &f));
    EXPECT_EQ(f.id, 0x601u + i * 2);
    EXPECT_EQ(f.data[0], i);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
}

TEST_F(VirtualCan, DropsMalformedPacketsAndCountsThem) {
  auto b = Join();
  // A raw member that sends a 15-byte packet and a frame with dlc 9.
  const int fd = socket(AF_UNIX, SOCK_SEQPACKET, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strcpy(addr.sun_path, path_.c_str());
  ASSERT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  std::uint8_t bytes[16] = {0x81, 0x01, 0, 0, 9};
  ASSERT_EQ(send(fd, bytes, 15, 0), 15);
  ASSERT_EQ(send(fd, bytes, 16, 0), 16);
  can::Frame f;
  EXPECT_FALSE(ReceiveWithin(*b, 50000, &f));
  EXPECT_EQ(hub_->dropped_frames(), 2u);
  close(fd);
}

TEST_F(VirtualCan, ReportsAClosedHubOnReceive) {
  auto a = Join();
  hub_.reset();
  can::Frame f;
  std::int64_t stamp;
  bool got = false;
  const Status s = a->Receive(&f, &stamp, &got, 200000);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("hub closed"), std::string::npos) << s.message();
  EXPECT_TRUE(a->health().bus_off);
}

TEST(VirtualCanConnect, NamesThePathWhenNoHubListens) {
  std::unique_ptr<CanBus> b;
  const Status s = OpenCanBus("virtual:/tmp/armeye-no-such-hub.sock", &b);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("virtual:/tmp/armeye-no-such-hub.sock: connect"), std::string::npos)
      << s.message();
}

TEST(VirtualCanHubStart, RejectsAPathTooLongForAUnixSocket) {
  std::unique_ptr<VirtualCanHub> hub;
  const Status s = VirtualCanHub::Start("/tmp/" + std::string(200, 'x'), &hub);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("longer than"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace armeye
