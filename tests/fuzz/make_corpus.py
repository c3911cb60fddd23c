#!/usr/bin/env python3
"""Writes the seed inputs of the fuzz targets (corpus/<target>/). Run from anywhere; python3 only.
The seeds are valid examples of each input, so the fuzzers start from the real formats."""
import os, struct, zlib, shutil

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(os.path.dirname(here))

def put(target, name, data):
    d = os.path.join(here, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())

def wire(cob, data=b"", ext=False, rtr=False, err=False):
    can_id = cob | (0x80000000 if ext else 0) | (0x40000000 if rtr else 0) | (0x20000000 if err else 0)
    return struct.pack("<IB3x", can_id, len(data)) + data.ljust(8, b"\0")

# CANopen / CiA 402 traffic of one drive (node 3): NMT, SYNC, heartbeat, EMCY, SDO, PDOs, errors.
put("can_frames", "nmt_start", wire(0x000, bytes([0x01, 3])))
put("can_frames", "sync", wire(0x080))
put("can_frames", "heartbeat_operational", wire(0x703, bytes([0x05])))
put("can_frames", "emcy_following_error", wire(0x083, bytes([0x11, 0x86, 0x80, 0, 0, 0, 0, 0])))
put("can_frames", "sdo_download_6060", wire(0x603, bytes([0x2F, 0x60, 0x60, 0, 8, 0, 0, 0])))
put("can_frames", "sdo_upload_response", wire(0x583, bytes([0x43, 0x64, 0x60, 0, 0x10, 0x27, 0, 0])))
put("can_frames", "sdo_abort", wire(0x583, bytes([0x80, 0x60, 0x60, 0, 0, 0, 2, 6])))
put("can_frames", "rpdo1", wire(0x203, bytes([0x0F, 0, 0xE8, 0x03, 0, 0])))
put("can_frames", "tpdo1_tpdo2", wire(0x183, bytes([0x37, 0x12, 0x10, 0x27, 0, 0])) +
    wire(0x283, bytes([0x64, 0, 0, 0])))
put("can_frames", "error_bus_off", wire(0x040, bytes(8), err=True))
put("can_frames", "extended_remote", wire(0x1234567, b"", ext=True, rtr=True))

# Modbus TCP: a read-holding-registers answer (MBAP tid 1, unit 1, fc 3, 6 registers).
regs = struct.pack(">6H", 0x0003, 0x0000, 0x2710, 0x0000, 0x0064, 0)
put("modbus_responses", "read_6_registers",
    struct.pack(">HHHBBB", 1, 0, 3 + len(regs), 1, 3, len(regs)) + regs + bytes([3, 4, 5, 6, 1, 1]))
put("modbus_responses", "exception_illegal_address", struct.pack(">HHHBBB", 1, 0, 3, 1, 0x83, 2))

# V4L2: a GREY frame of 16 x 12 and a truncated YUYV one.
put("v4l2_buffers", "grey_16x12", bytes(range(192)) + bytes(12))
put("v4l2_buffers", "yuyv_short", bytes([0x80, 0x10]) * 100 + bytes([1] * 10))
put("v4l2_buffers", "jpeg_soi", bytes([0xFF, 0xD8, 0xFF, 0xE0]) + bytes(40) + bytes([2] * 12))

# DDS requests: the request id is the tail, the fields come from the end of the input.
put("dds_requests", "door", b"door-1" + bytes(24))
put("dds_requests", "pixel", b"pixel-2" + struct.pack("<iiBIi", 300, 200, 2, 0, 0) + bytes(8))
put("dds_requests", "bad_id", b"has space/and\xff" + bytes(16))

# Configuration: the shipped files.
for name in ("sim.yaml", "daemon.yaml", "robot.example.yaml"):
    shutil.copy(os.path.join(root, "configs", name), os.path.join(here, "corpus", "config_yaml", name)) \
        if os.path.isdir(os.path.join(here, "corpus", "config_yaml")) else (
        os.makedirs(os.path.join(here, "corpus", "config_yaml")),
        shutil.copy(os.path.join(root, "configs", name), os.path.join(here, "corpus", "config_yaml", name)))

# scan.yaml for the fuzz target's folder (8 x 6 images frame_0.png, frame_1.png, gt files).
put("scan_folder", "two_frames", """format: armeye-scan/1
name: fuzz
depth_unit_m: 0.0001
camera: {width: 8, height: 6, fx: 10, fy: 10, cx: 3.5, cy: 2.5, distortion: [0, 0, 0, 0, 0]}
reference: 0
frames:
  - image: frame_0.png
    T_base_camera: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    gt_depth: gt/depth.png
    joints_rad: [0.1, -0.2]
    stamp_ns: 1000
  - image: frame_1.png
    T_base_camera: [1, 0, 0, 0.01, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
ground_truth:
  labels: gt/labels.png
  handle: gt/handle.json
incomplete: "drive 2 faulted"
""")

def png(width, height, bit_depth, rows):
    def chunk(kind, payload):
        c = kind + payload
        return struct.pack(">I", len(payload)) + c + struct.pack(">I", zlib.crc32(c) & 0xFFFFFFFF)
    raw = b"".join(b"\0" + r for r in rows)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, bit_depth, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))

# Image files: the first byte picks the reader (0 depth, 1 image, 2 labels, 3 PLY, 4 handle JSON).
put("image_files", "depth_png", b"\0" + png(4, 3, 16, [struct.pack(">4H", 0, 5000, 12000, 65535)] * 3))
put("image_files", "gray_png", b"\1" + png(4, 3, 8, [bytes([0, 80, 160, 255])] * 3))
put("image_files", "labels_png", b"\2" + png(4, 3, 16, [struct.pack(">4H", 0, 1, 2, 2)] * 3))
ply = (b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
       b"property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
       b"property uint label\nend_header\n" +
       struct.pack("<fffBBBI", 0.1, 0.2, 0.9, 255, 0, 0, 1) + struct.pack("<fffBBBI", 0.2, 0.1, 1.0, 0, 255, 0, 2))
put("image_files", "cloud_ply", b"\3" + ply)
put("image_files", "handle_json", b"\4" + b'{"found": true, "center_base_m": [0.5, 0, 1], '
    b'"axes_base": [[1, 0, 0], [0, 0, 1], [0, -1, 0]], "size_m": [0.12, 0.02, 0.05]}')
put("image_files", "handle_not_found", b"\4" + b'{"found": false, "reason": "one cluster"}')
