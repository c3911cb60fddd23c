#include "armeye/protocols/modbus_registers.hpp"

#include <gtest/gtest.h>

namespace armeye::modbus {
namespace {

TEST(ModbusWordOrder, BigPutsTheHighWordFirst) {
  std::uint16_t r[2];
  EncodeU32(0x12345678, WordOrder::kBig, r);
  EXPECT_EQ(r[0], 0x1234);
  EXPECT_EQ(r[1], 0x5678);
  EXPECT_EQ(RegistersToBytes({r[0], r[1]}), (std::vector<std::uint8_t>{0x12, 0x34, 0x56, 0x78}));
  EXPECT_EQ(DecodeU32(r, WordOrder::kBig), 0x12345678u);
}

TEST(ModbusWordOrder, LittlePutsTheLowWordFirst) {
  std::uint16_t r[2];
  EncodeU32(0x12345678, WordOrder::kLittle, r);
  EXPECT_EQ(RegistersToBytes({r[0], r[1]}), (std::vector<std::uint8_t>{0x56, 0x78, 0x12, 0x34}));
  EXPECT_EQ(DecodeU32(r, WordOrder::kLittle), 0x12345678u);
  EXPECT_NE(DecodeU32(r, WordOrder::kBig), 0x12345678u);
}

TEST(ModbusWordOrder, NegativeCountsRoundTripInBothOrders) {
  for (WordOrder o : {WordOrder::kBig, WordOrder::kLittle}) {
    std::uint16_t r[2];
    EncodeI32(-123456, o, r);
    EXPECT_EQ(DecodeI32(r, o), -123456);
  }
  std::uint16_t r[2];
  EncodeI32(-2, WordOrder::kBig, r);
  EXPECT_EQ(r[0], 0xFFFF);
  EXPECT_EQ(r[1], 0xFFFE);
}

TEST(ModbusWordOrder, ParsesOnlyBigAndLittle) {
  WordOrder o;
  EXPECT_TRUE(ParseWordOrder("little", &o));
  EXPECT_EQ(o, WordOrder::kLittle);
  EXPECT_FALSE(ParseWordOrder("ABCD", &o));
}

TEST(ModbusRegisterMap, DefaultMapIsValidAndReadInOneSpan) {
  RegisterMap m;
  std::string err;
  ASSERT_TRUE(m.IsValid(&err)) << err;
  int start, count;
  m.FeedbackSpan(&start, &count);
  EXPECT_EQ(start, 3);
  EXPECT_EQ(count, 6);  // status 3, position 4-5, velocity 6-7, fault 8
}

TEST(ModbusRegisterMap, RejectsOverlapsAndOutOfRangeNamingTheRegister) {
  RegisterMap m;
  m.target = 0;
  std::string err;
  EXPECT_FALSE(m.IsValid(&err));
  EXPECT_EQ(err, "registers.control_word overlaps registers.target");
  m = RegisterMap{};
  m.actual_position = 65535;
  EXPECT_FALSE(m.IsValid(&err));
  EXPECT_NE(err.find("registers.actual_position"), std::string::npos);
  m = RegisterMap{};
  m.actual_velocity = -1;
  m.fault_code = -1;
  EXPECT_TRUE(m.IsValid(&err)) << err;
  m.status_word = 500;
  EXPECT_FALSE(m.IsValid(&err));  // feedback no longer fits one read
}

TEST(ModbusRegisterMap, CommandIsOneWriteWhenControlAndTargetAreAdjacent) {
  RegisterMap m;  // control 0, target 1-2
  auto w = EncodeCommand(m, kControlEnable, 0x00010002);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0], (RegisterWrite{0, {0x0001, 0x0001, 0x0002}}));
  m.word_order = WordOrder::kLittle;
  w = EncodeCommand(m, kControlEnable | kControlFaultReset, -1);
  EXPECT_EQ(w[0], (RegisterWrite{0, {0x0003, 0xFFFF, 0xFFFF}}));
  m.control_word = 10;
  w = EncodeCommand(m, 1, 0x00050006);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0], (RegisterWrite{1, {0x0006, 0x0005}}));
  EXPECT_EQ(w[1], (RegisterWrite{10, {0x0001}}));
}

TEST(ModbusFeedback, EncodesAndDecodesTheRegisterImage) {
  RegisterMap m;
  m.word_order = WordOrder::kLittle;
  int start, count;
  m.FeedbackSpan(&start, &count);
  std::vector<std::uint16_t> regs(count);
  const ServoFeedback fb{kStatusReady | kStatusEnabled, -70000, 1234, 0x0042};
  EncodeFeedback(m, fb, start, &regs);
  // -70000 = 0xFFFEEE90: low word 0xEE90 first.
  EXPECT_EQ(regs, (std::vector<std::uint16_t>{0x0003, 0xEE90, 0xFFFE, 0x04D2, 0x0000, 0x0042}));
  ServoFeedback back;
  ASSERT_TRUE(DecodeFeedback(m, start, regs, &back));
  EXPECT_EQ(back, fb);
  regs.pop_back();
  EXPECT_FALSE(DecodeFeedback(m, start, regs, &back));
}

}  // namespace
}  // namespace armeye::modbus
