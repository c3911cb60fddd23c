// The Modbus JointBus over RTU, against a byte-level servo on a pseudo-terminal: checks the exact
// request frames (unit, function, addresses, word order, CRC) and the decoding of the answers.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <unistd.h>

#include <atomic>
#include <mutex>
#include <thread>

#include "armeye/drivers/modbus_joints.hpp"

namespace armeye {
namespace {

std::uint16_t Crc16(const std::vector<std::uint8_t>& b, std::size_t n) {
  std::uint16_t crc = 0xFFFF;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= b[i];
    for (int k = 0; k < 8; ++k) crc = (crc & 1) ? (crc >> 1) ^ 0xA001 : crc >> 1;
  }
  return crc;
}

void AppendCrc(std::vector<std::uint8_t>* b) {
  const std::uint16_t crc = Crc16(*b, b->size());
  b->push_back(crc & 0xFF);
  b->push_back(crc >> 8);
}

/// A servo (unit 7) answering function codes 0x02, 0x03 and 0x10 on the pty master.
class RtuServo {
 public:
  explicit RtuServo(int fd) : fd_(fd), thread_([this] { Run(); }) {}
  ~RtuServo() {
    stop_ = true;
    thread_.join();
  }
  std::vector<std::vector<std::uint8_t>> requests() {
    std::lock_guard<std::mutex> l(mu_);
    return requests_;
  }
  /// Sets a holding register (under the lock the server answers under).
  void Set(int address, std::uint16_t value) {
    std::lock_guard<std::mutex> l(mu_);
    regs[address] = value;
  }
  std::atomic<bool> silent{false};

 private:
  void Run() {
    std::vector<std::uint8_t> in;
    while (!stop_) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 5) <= 0) continue;
      std::uint8_t buf[256];
      const ssize_t n = read(fd_, buf, sizeof buf);
      if (n <= 0) continue;
      in.insert(in.end(), buf, buf + n);
      std::size_t need = 8;
      if (in.size() >= 7 && in[1] == 0x10) need = 9 + in[6];
      if (in.size() < need) continue;
      std::vector<std::uint8_t> req(in.begin(), in.begin() + need);
      in.erase(in.begin(), in.begin() + need);
      std::unique_lock<std::mutex> lock(mu_);
      requests_.push_back(req);
      if (silent || Crc16(req, need - 2) != (req[need - 2] | (req[need - 1] << 8))) continue;
      const int addr = (req[2] << 8) | req[3], count = (req[4] << 8) | req[5];
      std::vector<std::uint8_t> rsp;  // element-wise: GCC 12 under TSan misreads range copies
      rsp.push_back(req[0]);
      rsp.push_back(req[1]);
      if (req[1] == 0x03) {
        rsp.push_back(static_cast<std::uint8_t>(2 * count));
        for (int i = 0; i < count; ++i) {
          rsp.push_back(regs[addr + i] >> 8);
          rsp.push_back(regs[addr + i] & 0xFF);
        }
      } else if (req[1] == 0x02) {
        rsp.push_back(1);
        rsp.push_back(0);  // e-stop released
      } else if (req[1] == 0x10) {
        for (int i = 0; i < count; ++i) regs[addr + i] = (req[7 + 2 * i] << 8) | req[8 + 2 * i];
        for (std::size_t k = 2; k < 6; ++k) rsp.push_back(req[k]);
        // Enabling makes the status word report enabled.
        regs[3] = (regs[0] & 1) ? 0x0003 : 0x0001;
      }
      AppendCrc(&rsp);
      lock.unlock();
      if (write(fd_, rsp.data(), rsp.size()) != static_cast<ssize_t>(rsp.size())) return;
    }
  }
  int fd_;
  std::atomic<bool> stop_{false};
  std::mutex mu_;
  std::uint16_t regs[16] = {};  ///< guarded by mu_
  std::vector<std::vector<std::uint8_t>> requests_;
  std::thread thread_;
};

class ModbusRtu : public ::testing::Test {
 protected:
  void SetUp() override {
    char name[128];
    ASSERT_EQ(openpty(&master_, &slave_, name, nullptr, nullptr), 0);
    device_ = name;
    servo_ = std::make_unique<RtuServo>(master_);
    config_.rtu = ModbusRtuConfig{device_, 115200, 'N', 8, 1};
    config_.timeout_ms = 50;
    config_.retries = 1;
    config_.registers.word_order = modbus::WordOrder::kLittle;
    config_.estop_discrete_input = 5;
    joint_.name = "j7";
    joint_.bus = JointConfig::Bus::kModbus;
    joint_.unit_id = 7;
    joint_.counts_per_rev = 1000;
    joint_.gear_ratio = 1;
    joint_.min_rad = -1000;
    joint_.max_rad = 1000;
    joint_.max_velocity_rad_s = 1;
    joint_.max_acceleration_rad_s2 = 1;
  }
  void TearDown() override {
    servo_.reset();
    close(master_);
    close(slave_);
  }
  int master_ = -1, slave_ = -1;
  std::string device_;
  std::unique_ptr<RtuServo> servo_;
  ModbusConfig config_;
  JointConfig joint_;
};

TEST_F(ModbusRtu, SendsExactFramesAndDecodesLittleEndianWords) {
  // Position -2 counts in little word order: low word 0xFFFE first, then 0xFFFF.
  servo_->Set(3, 0x0001);
  servo_->Set(4, 0xFFFE);
  servo_->Set(5, 0xFFFF);
  ModbusJointBus bus(config_, {joint_});
  const Status o = bus.Open();
  ASSERT_TRUE(o.ok()) << o.message();
  std::vector<JointState> st;
  const Status r = bus.Read(&st);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_NEAR(st[0].position_rad, joint_.ToRad(-2), 1e-12);
  const Status e = bus.Enable();
  ASSERT_TRUE(e.ok()) << e.message();
  const Status w = bus.Write({joint_.ToRad(0x00012345)});
  ASSERT_TRUE(w.ok()) << w.message();
  const auto req = servo_->requests();
  ASSERT_GE(req.size(), 4u);
  // Read holding registers 3..8 of unit 7.
  std::vector<std::uint8_t> read = {0x07, 0x03, 0x00, 0x03, 0x00, 0x06};
  AppendCrc(&read);
  EXPECT_EQ(req[0], read);
  // Read the e-stop discrete input 5.
  std::vector<std::uint8_t> estop = {0x07, 0x02, 0x00, 0x05, 0x00, 0x01};
  AppendCrc(&estop);
  EXPECT_EQ(req[1], estop);
  // The last write: control word 1 (enable), target 0x00012345 low word first.
  std::vector<std::uint8_t> write = {0x07, 0x10, 0x00, 0x00, 0x00, 0x03, 0x06,
                                     0x00, 0x01, 0x23, 0x45, 0x00, 0x01};
  AppendCrc(&write);
  EXPECT_EQ(req.back(), write);
  EXPECT_EQ(bus.endpoint(), "rtu " + device_ + " 115200 8N1");
}

TEST_F(ModbusRtu, ASilentServoTimesOutAfterTheRetries) {
  ModbusJointBus bus(config_, {joint_});
  ASSERT_TRUE(bus.Open().ok());
  servo_->silent = true;
  std::vector<JointState> st;
  const Status s = bus.Read(&st);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j7 (Modbus unit 7)"), std::string::npos) << s.message();
  EXPECT_TRUE(st[0].fault);
}

TEST_F(ModbusRtu, NamesAMissingSerialDevice) {
  config_.rtu->device = "/dev/armeye-no-such-tty";
  ModbusJointBus bus(config_, {joint_});
  const Status s = bus.Open();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("rtu /dev/armeye-no-such-tty"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace armeye
