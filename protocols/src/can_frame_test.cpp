#include "armeye/protocols/can_frame.hpp"

#include <gtest/gtest.h>

namespace armeye::can {
namespace {

TEST(CanWire, EncodesStandardFrameAsStructCanFrameBytes) {
  Frame f;
  f.id = 0x181;
  f.dlc = 3;
  f.data = {0xAA, 0xBB, 0xCC, 0xDD, 0, 0, 0, 0};  // byte 3 beyond dlc must not be sent
  const WireFrame w = EncodeWire(f);
  const WireFrame expected = {0x81, 0x01, 0x00, 0x00, 0x03, 0, 0, 0,
                              0xAA, 0xBB, 0xCC, 0x00, 0,    0, 0, 0};
  EXPECT_EQ(w, expected);
}

TEST(CanWire, SetsExtendedRemoteAndErrorFlagsInTheTopBits) {
  Frame f;
  f.id = 0x12345678;
  f.extended = true;
  f.remote = true;
  EXPECT_EQ(EncodeWire(f)[3], 0x80 | 0x40 | 0x12);
  Frame e;
  e.error = true;
  e.id = 0x40;  // CAN_ERR_BUSOFF
  e.dlc = 8;
  const WireFrame w = EncodeWire(e);
  EXPECT_EQ(w[0], 0x40);
  EXPECT_EQ(w[3], 0x20);
}

TEST(CanWire, RoundTripsEveryFieldOfAFrame) {
  Frame f;
  f.id = 0x1ABCDEF0 & kExtendedMask;
  f.extended = true;
  f.dlc = 8;
  f.data = {1, 2, 3, 4, 5, 6, 7, 8};
  const WireFrame w = EncodeWire(f);
  Frame g;
  std::string err;
  ASSERT_TRUE(DecodeWire(w.data(), w.size(), &g, &err)) << err;
  EXPECT_EQ(f, g);
}

TEST(CanWire, RejectsWrongSizeAndDlcAboveEight) {
  WireFrame w{};
  Frame f;
  std::string err;
  EXPECT_FALSE(DecodeWire(w.data(), 15, &f, &err));
  EXPECT_NE(err.find("15 bytes"), std::string::npos);
  w[4] = 9;
  EXPECT_FALSE(DecodeWire(w.data(), w.size(), &f, &err));
  EXPECT_NE(err.find("dlc 9"), std::string::npos);
  w[4] = 0;
  w[1] = 0x08;  // id 0x800 in a standard frame
  EXPECT_FALSE(DecodeWire(w.data(), w.size(), &f, &err));
}

TEST(CanFrame, ValidatesIdentifierWidthAndDlc) {
  Frame f;
  f.id = 0x800;
  std::string err;
  EXPECT_FALSE(f.IsValid(&err));
  EXPECT_NE(err.find("11-bit"), std::string::npos);
  f.extended = true;
  EXPECT_TRUE(f.IsValid(&err));
  f.dlc = 9;
  EXPECT_FALSE(f.IsValid(&err));
}

// Found by tests/fuzz/fuzz_can_frames: DecodeWire accepted an error frame whose class bits
// exceed 11 bits, and IsValid then refused the frame it had produced.
TEST(CanFrame, ErrorFramesWithWideClassBitsAreValidAndRoundTrip) {
  WireFrame w{};
  w[2] = 0x60;
  w[3] = 0x61;  // can_id 0x61600000: RTR | ERR, class bits 0x01600000
  Frame f;
  std::string err;
  ASSERT_TRUE(DecodeWire(w.data(), w.size(), &f, &err)) << err;
  EXPECT_TRUE(f.error);
  EXPECT_TRUE(f.IsValid(&err)) << err;
  Frame again;
  const WireFrame back = EncodeWire(f);
  ASSERT_TRUE(DecodeWire(back.data(), back.size(), &again, &err));
  EXPECT_EQ(again, f);
}

TEST(CanFrame, PrintsCandumpStyle) {
  Frame f;
  f.id = 0x601;
  f.dlc = 2;
  f.data[0] = 0x40;
  f.data[1] = 0x0A;
  EXPECT_EQ(ToString(f), "601#400A");
  Frame r;
  r.id = 0x1234567;
  r.extended = true;
  r.remote = true;
  EXPECT_EQ(ToString(r), "01234567#R");
}

TEST(CanErrorFrame, DecodesBusOff) {
  Frame f;
  f.error = true;
  f.id = 0x40;
  f.dlc = 8;
  const ErrorFrameInfo e = DecodeErrorFrame(f);
  EXPECT_TRUE(e.bus_off);
  EXPECT_FALSE(e.error_passive());
  EXPECT_EQ(e.Describe(), "bus-off");
}

TEST(CanErrorFrame, DecodesErrorPassiveWithCounters) {
  Frame f;
  f.error = true;
  f.id = 0x04 | 0x200;  // CAN_ERR_CRTL | CAN_ERR_CNT
  f.dlc = 8;
  f.data = {0, 0x20, 0, 0, 0, 0, 130, 5};  // CAN_ERR_CRTL_TX_PASSIVE, tec 130, rec 5
  const ErrorFrameInfo e = DecodeErrorFrame(f);
  EXPECT_TRUE(e.controller_problem);
  EXPECT_TRUE(e.tx_passive);
  EXPECT_TRUE(e.error_passive());
  EXPECT_EQ(e.tx_error_count, 130);
  EXPECT_EQ(e.rx_error_count, 5);
  EXPECT_EQ(e.Describe(), "tx error-passive (tec 130 rec 5)");
}

TEST(CanErrorFrame, IgnoresDataFrames) {
  Frame f;
  f.id = 0x40;
  f.dlc = 8;
  f.data[1] = 0xFF;
  const ErrorFrameInfo e = DecodeErrorFrame(f);
  EXPECT_FALSE(e.bus_off);
  EXPECT_FALSE(e.rx_passive);
}

}  // namespace
}  // namespace armeye::can
