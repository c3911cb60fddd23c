#include "armeye/protocols/canopen.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace armeye::canopen {
namespace {

std::vector<std::uint8_t> Bytes(const Frame& f) {
  return {f.data.begin(), f.data.begin() + f.dlc};
}
using B = std::vector<std::uint8_t>;

TEST(CanopenNmt, EncodesStartAndStopForOneNodeAndAll) {
  const Frame start = EncodeNmt(NmtCommand::kStart, 3);
  EXPECT_EQ(start.id, 0x000u);
  EXPECT_EQ(Bytes(start), (B{0x01, 0x03}));
  EXPECT_EQ(Bytes(EncodeNmt(NmtCommand::kStop, 0)), (B{0x02, 0x00}));
  EXPECT_EQ(Bytes(EncodeNmt(NmtCommand::kEnterPreOperational, 5)), (B{0x80, 0x05}));
  EXPECT_EQ(Bytes(EncodeNmt(NmtCommand::kResetNode, 1)), (B{0x81, 0x01}));
  EXPECT_EQ(Bytes(EncodeNmt(NmtCommand::kResetCommunication, 1)), (B{0x82, 0x01}));
}

TEST(CanopenNmt, DecodesAndRejectsUnknownCommands) {
  NmtCommand c;
  std::uint8_t node;
  std::string err;
  ASSERT_TRUE(DecodeNmt(EncodeNmt(NmtCommand::kStart, 7), &c, &node, &err));
  EXPECT_EQ(c, NmtCommand::kStart);
  EXPECT_EQ(node, 7);
  Frame bad = EncodeNmt(NmtCommand::kStart, 7);
  bad.data[0] = 0x03;
  EXPECT_FALSE(DecodeNmt(bad, &c, &node, &err));
  EXPECT_NE(err.find("0x03"), std::string::npos);
  bad = EncodeNmt(NmtCommand::kStart, 7);
  bad.dlc = 1;
  EXPECT_FALSE(DecodeNmt(bad, &c, &node, &err));
}

TEST(CanopenHeartbeat, EncodesStateOnCob700PlusNode) {
  const Frame f = EncodeHeartbeat(0x12, NmtState::kOperational);
  EXPECT_EQ(f.id, 0x712u);
  EXPECT_EQ(Bytes(f), (B{0x05}));
  EXPECT_EQ(Bytes(EncodeHeartbeat(1, NmtState::kPreOperational)), (B{0x7F}));
  EXPECT_EQ(Bytes(EncodeHeartbeat(1, NmtState::kBootUp)), (B{0x00}));
  std::uint8_t node;
  NmtState s;
  std::string err;
  ASSERT_TRUE(DecodeHeartbeat(f, &node, &s, &err));
  EXPECT_EQ(node, 0x12);
  EXPECT_EQ(s, NmtState::kOperational);
  Frame toggled = EncodeHeartbeat(2, NmtState::kStopped);
  toggled.data[0] |= 0x80;  // node-guarding toggle bit is ignored
  ASSERT_TRUE(DecodeHeartbeat(toggled, &node, &s, &err));
  EXPECT_EQ(s, NmtState::kStopped);
  Frame bad = EncodeHeartbeat(2, NmtState::kStopped);
  bad.data[0] = 0x06;
  EXPECT_FALSE(DecodeHeartbeat(bad, &node, &s, &err));
}

TEST(CanopenSync, IsCob080WithOptionalCounter) {
  const Frame s = EncodeSync();
  EXPECT_EQ(s.id, 0x080u);
  EXPECT_EQ(s.dlc, 0);
  EXPECT_TRUE(IsSync(s));
  const Frame c = EncodeSync(7);
  EXPECT_EQ(Bytes(c), (B{0x07}));
  EXPECT_TRUE(IsSync(c));
  EXPECT_FALSE(IsSync(EncodeEmcy(1, {})));
}

TEST(CanopenEmcy, EncodesCodeRegisterAndManufacturerBytes) {
  Emcy e;
  e.error_code = 0x2310;
  e.error_register = 0x03;
  e.manufacturer = {0xDE, 0xAD, 0xBE, 0xEF, 0x01};
  const Frame f = EncodeEmcy(4, e);
  EXPECT_EQ(f.id, 0x084u);
  EXPECT_EQ(Bytes(f), (B{0x10, 0x23, 0x03, 0xDE, 0xAD, 0xBE, 0xEF, 0x01}));
  std::uint8_t node;
  Emcy d;
  std::string err;
  ASSERT_TRUE(DecodeEmcy(f, &node, &d, &err));
  EXPECT_EQ(node, 4);
  EXPECT_EQ(d, e);
  EXPECT_FALSE(DecodeEmcy(EncodeSync(), &node, &d, &err));  // SYNC shares function code 0x080
}

TEST(CanopenEmcy, DescribesCodesBySpecificEntryThenClass) {
  EXPECT_EQ(DescribeEmcyCode(0x2310), "0x2310 continuous over-current");
  EXPECT_EQ(DescribeEmcyCode(0x8611), "0x8611 following error");
  EXPECT_EQ(DescribeEmcyCode(0x4399), "0x4399 temperature");
  EXPECT_EQ(DescribeEmcyCode(0xFF42), "0xFF42 device specific");
  EXPECT_EQ(DescribeEmcyCode(0x0000), "0x0000 error reset or no error");
}

TEST(CanopenSdo, EncodesExpeditedDownloadForEachSize) {
  // Mode of operation 0x6060:00 = 8 (one byte): cs 0x2F.
  const Frame mode = EncodeSdoDownload(2, 0x6060, 0x00, 8, 1);
  EXPECT_EQ(mode.id, 0x602u);
  EXPECT_EQ(Bytes(mode), (B{0x2F, 0x60, 0x60, 0x00, 0x08, 0x00, 0x00, 0x00}));
  EXPECT_EQ(Bytes(EncodeSdoDownload(2, 0x1017, 0, 100, 2)),
            (B{0x2B, 0x17, 0x10, 0x00, 0x64, 0x00, 0x00, 0x00}));
  EXPECT_EQ(Bytes(EncodeSdoDownload(2, 0x2000, 1, 0x00ABCDEF, 3)),
            (B{0x27, 0x00, 0x20, 0x01, 0xEF, 0xCD, 0xAB, 0x00}));
  EXPECT_EQ(Bytes(EncodeSdoDownload(2, 0x607D, 2, 0xFFFFFF9C, 4)),
            (B{0x23, 0x7D, 0x60, 0x02, 0x9C, 0xFF, 0xFF, 0xFF}));
  // Bytes beyond the size are zero even when the value has more.
  EXPECT_EQ(Bytes(EncodeSdoDownload(2, 0x6060, 0, 0x1234, 1)),
            (B{0x2F, 0x60, 0x60, 0x00, 0x34, 0x00, 0x00, 0x00}));
}

TEST(CanopenSdo, EncodesUploadRequestResponsesAndAbort) {
  EXPECT_EQ(Bytes(EncodeSdoUpload(5, 0x6041, 0)), (B{0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0}));
  const Frame up = EncodeSdoUploadResponse(5, 0x6041, 0, 0x0237, 2);
  EXPECT_EQ(up.id, 0x585u);
  EXPECT_EQ(Bytes(up), (B{0x4B, 0x41, 0x60, 0x00, 0x37, 0x02, 0x00, 0x00}));
  EXPECT_EQ(Bytes(EncodeSdoUploadResponse(5, 0x6064, 0, 0x12345678, 4)),
            (B{0x43, 0x64, 0x60, 0x00, 0x78, 0x56, 0x34, 0x12}));
  EXPECT_EQ(Bytes(EncodeSdoDownloadResponse(5, 0x6060, 0)),
            (B{0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0}));
  const Frame abort = EncodeSdoAbort(5, 0x2000, 3, kSdoAbortNoObject, true);
  EXPECT_EQ(abort.id, 0x585u);
  EXPECT_EQ(Bytes(abort), (B{0x80, 0x00, 0x20, 0x03, 0x00, 0x00, 0x02, 0x06}));
  EXPECT_EQ(EncodeSdoAbort(5, 0x2000, 3, kSdoAbortTimeout, false).id, 0x605u);
}

TEST(CanopenSdo, ServerDecodesRequestsAndAbortsSegmentedTransfers) {
  std::uint8_t node;
  SdoRequest r;
  std::uint32_t abort;
  std::string err;
  ASSERT_TRUE(DecodeSdoRequest(EncodeSdoDownload(9, 0x1017, 0, 250, 2), &node, &r, &abort, &err));
  EXPECT_EQ(node, 9);
  EXPECT_EQ(r, (SdoRequest{SdoRequest::Kind::kDownload, 0x1017, 0, 250, 2}));
  ASSERT_TRUE(DecodeSdoRequest(EncodeSdoUpload(9, 0x6064, 0), &node, &r, &abort, &err));
  EXPECT_EQ(r.kind, SdoRequest::Kind::kUpload);
  EXPECT_EQ(r.index, 0x6064);
  Frame seg = EncodeSdoDownload(9, 0x1008, 0, 0, 4);
  seg.data[0] = 0x21;  // initiate download, segmented, size indicated
  EXPECT_FALSE(DecodeSdoRequest(seg, &node, &r, &abort, &err));
  EXPECT_EQ(abort, kSdoAbortCommandSpecifier);
  seg.data[0] = 0xA0;  // block upload
  EXPECT_FALSE(DecodeSdoRequest(seg, &node, &r, &abort, &err));
  EXPECT_EQ(abort, kSdoAbortCommandSpecifier);
}

TEST(CanopenSdo, ClientDecodesResponsesWithAndWithoutSize) {
  std::uint8_t node;
  SdoResponse r;
  std::string err;
  ASSERT_TRUE(
      DecodeSdoResponse(EncodeSdoUploadResponse(3, 0x6061, 0, 0xFFFFFF08, 1), &node, &r, &err));
  EXPECT_EQ(r, (SdoResponse{SdoResponse::Kind::kUpload, 0x6061, 0, 0x08, 1}));
  Frame nosize = EncodeSdoUploadResponse(3, 0x6064, 0, 0xCAFEBABE, 4);
  nosize.data[0] = 0x42;  // expedited, size not indicated
  ASSERT_TRUE(DecodeSdoResponse(nosize, &node, &r, &err));
  EXPECT_EQ(r.size, 0);
  EXPECT_EQ(r.value, 0xCAFEBABEu);
  ASSERT_TRUE(
      DecodeSdoResponse(EncodeSdoAbort(3, 0x6060, 0, kSdoAbortValueRange, true), &node, &r, &err));
  EXPECT_EQ(r.kind, SdoResponse::Kind::kAbort);
  EXPECT_EQ(r.value, kSdoAbortValueRange);
  EXPECT_EQ(DescribeSdoAbort(r.value), "0x06090030 value range of parameter exceeded");
  EXPECT_FALSE(DecodeSdoResponse(EncodeSdoUpload(3, 0x6064, 0), &node, &r, &err));
}

TEST(CanopenPdo, EncodesRpdo1ControlwordAndTargetLittleEndian) {
  const Frame f = EncodeRpdo1(1, {0x000F, -1000});
  EXPECT_EQ(f.id, 0x201u);
  EXPECT_EQ(Bytes(f), (B{0x0F, 0x00, 0x18, 0xFC, 0xFF, 0xFF}));
  std::uint8_t node;
  DriveCommand c;
  std::string err;
  ASSERT_TRUE(DecodeRpdo1(f, &node, &c, &err));
  EXPECT_EQ(c, (DriveCommand{0x000F, -1000}));
}

TEST(CanopenPdo, EncodesTpdo1StatuswordPositionAndTpdo2Velocity) {
  const Frame f = EncodeTpdo1(2, {0x1637, 0x01020304});
  EXPECT_EQ(f.id, 0x182u);
  EXPECT_EQ(Bytes(f), (B{0x37, 0x16, 0x04, 0x03, 0x02, 0x01}));
  const Frame v = EncodeTpdo2(2, -2);
  EXPECT_EQ(v.id, 0x282u);
  EXPECT_EQ(Bytes(v), (B{0xFE, 0xFF, 0xFF, 0xFF}));
  std::uint8_t node;
  DriveFeedback fb;
  std::int32_t vel;
  std::string err;
  ASSERT_TRUE(DecodeTpdo1(f, &node, &fb, &err));
  EXPECT_EQ(fb, (DriveFeedback{0x1637, 0x01020304}));
  ASSERT_TRUE(DecodeTpdo2(v, &node, &vel, &err));
  EXPECT_EQ(vel, -2);
  Frame shortf = f;
  shortf.dlc = 5;
  EXPECT_FALSE(DecodeTpdo1(shortf, &node, &fb, &err));
}

TEST(CanopenPdo, MappingEntriesEncodeIndexSubindexAndBits) {
  EXPECT_EQ((PdoMapEntry{0x6040, 0, 16}).Encode(), 0x60400010u);
  EXPECT_EQ((PdoMapEntry{0x607A, 0, 32}).Encode(), 0x607A0020u);
  EXPECT_EQ(PdoMapEntry::Decode(0x60640020u), (PdoMapEntry{0x6064, 0, 32}));
  std::size_t bytes = 0;
  EXPECT_TRUE(PdoMappingBytes(Tpdo1Mapping(), &bytes));
  EXPECT_EQ(bytes, 6u);
  EXPECT_FALSE(PdoMappingBytes({{0x6064, 0, 32}, {0x606C, 0, 32}, {0x6041, 0, 16}}, &bytes));
  EXPECT_FALSE(PdoMappingBytes({{0x6064, 0, 12}}, &bytes));
}

}  // namespace
}  // namespace armeye::canopen
