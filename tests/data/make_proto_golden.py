#!/usr/bin/env python3
"""Writes tests/data/proto_golden.txt: wire bytes of the legcal protocol, from the spec in
common/include/legcal/proto/*.hpp re-implemented here with struct, binascii.crc_hqx (CRC-16/CCITT-FALSE) and a
bitwise CRC-32C, independently of the C++ code. tests/unit/common_proto_test.cpp compares the C++ encoders and
decoders against these bytes, so a change of the wire format shows in the diff of proto_golden.txt (and needs
this script changed on purpose).

Line format: NAME HEX. For CAN trains, HEX is per frame: id (u16 LE), len (u8), then len data bytes.
"""
import binascii
import struct
import sys


def crc16(b):
    return binascii.crc_hqx(bytes(b), 0xFFFF)


def crc32c(b):
    c = 0xFFFFFFFF
    for x in b:
        c ^= x
        for _ in range(8):
            c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1
    return c ^ 0xFFFFFFFF


assert crc16(b"123456789") == 0x29B1
assert crc32c(b"123456789") == 0xE3069283


def packet(msg_id, payload, seq, version=1):
    body = bytes([len(payload), msg_id, version, seq]) + payload
    return body + struct.pack("<H", crc16(body))


def frame(msg_id, payload, seq):
    return b"\xA5\x5A" + packet(msg_id, payload, seq)


def fixed(v, step):
    c = round(v / step)
    clipped = abs(c) > 32767
    return max(-32767, min(32767, c)), clipped


def sample_frame(sample_seq, t_us, hub_flags, imus):
    out = struct.pack("<IQB", sample_seq, t_us, hub_flags)
    for acc, gyr, mag, quat, flags, bus_err, clips in imus:
        vals, clip = [], False
        for group, step in ((acc, 0.005), (gyr, 0.001), (mag, 0.05), (quat, 1 / 16384)):
            for v in group:
                c, k = fixed(v, step)
                vals.append(c)
                clip |= k
        out += struct.pack("<13h", *vals)
        out += struct.pack("<BHH", flags | (0x02 if clip else 0), bus_err, clips)
    return out


def lever_arms():
    lever = [0.01 * (i + 1) * (-1) ** i for i in range(12)]  # 0.01, -0.02, 0.03, ...
    std = [0.001 * (i + 1) for i in range(12)]
    std[6] = float("nan")  # knee along-axis component unobservable
    axes = [0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0]
    body = struct.pack("<HIIBBBB", 1, 7, 1765584000, 1, 3, 0, 0)
    body += struct.pack("<12f", *lever) + struct.pack("<12f", *std) + struct.pack("<9f", *axes)
    assert len(body) == 146
    return body + struct.pack("<I", crc32c(body))


def device_info():
    return struct.pack("<QHBBHB3B3B3BHBHB", 0x0123456789ABCDEF, 0x0102, 0, 3, 14, 1,
                       2, 2, 1, 0, 1, 2, 3, 3, 1, 200, 16, 2000, 5)


SAMPLE = sample_frame(
    1000, 5_000_000_123, 0x04,
    [((0.0, 0.0, 9.81), (1.234, -0.5, 0.0), (20.0, -5.0, 40.0), (1.0, 0.0, 0.0, 0.0), 0x2F, 0, 0),
     ((200.0, -1.0, 9.0), (0.0, 33.0, -0.001), (0.0, 0.0, 0.0), (0.70710677, 0.70710677, 0.0, 0.0), 0x05, 3, 17),
     ((-9.81, 0.25, 0.125), (0.01, 0.02, 0.03), (-30.0, 10.0, 0.05), (0.5, -0.5, 0.5, -0.5), 0x1D, 65535, 1)])
assert len(SAMPLE) == 106


def can_id(prio, node, to_host):
    return (prio << 8) | (node << 2) | (int(to_host) << 1)


FD_LENGTHS = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64]


def can_train(pkt, cid, fd):
    chunk = 63 if fd else 7
    out, pos, idx = b"", 0, 0
    while pos < len(pkt):
        part = pkt[pos:pos + chunk]
        tail = idx | (0x80 if pos == 0 else 0) | (0x40 if pos + len(part) == len(pkt) else 0)
        data = bytes([tail]) + part
        if fd:
            data += bytes(next(l for l in FD_LENGTHS if l >= len(data)) - len(data))
        out += struct.pack("<HB", cid, len(data)) + data
        pos += len(part)
        idx += 1
    return out


def hid_reports(report_id, fr):
    out = b""
    for i in range(0, len(fr), 62):
        part = fr[i:i + 62]
        out += bytes([report_id, len(part)]) + part + bytes(62 - len(part))
    return out


def log_payload(text):
    t = text.encode()
    return struct.pack("<QBB", 123456789, 2, len(t)) + t


def main(path):
    g = {}
    g["frame_start_stream"] = frame(0x10, b"", 7)
    g["frame_stop_stream"] = frame(0x11, b"", 8)
    g["frame_get_lever_arms"] = frame(0x13, b"", 9)
    g["frame_get_device_info"] = frame(0x18, b"", 10)
    g["frame_recalibrate"] = frame(0x14, struct.pack("<I", 30000), 2)
    g["frame_set_config"] = frame(0x15, struct.pack("<HBHB", 400, 16, 2000, 1), 1)
    g["frame_time_sync"] = frame(0x16, struct.pack("<Q", 1765584000123456), 5)
    g["frame_reset_factory"] = frame(0x17, bytes([1]), 6)
    g["frame_ack"] = frame(0x20, struct.pack("<BBQ", 0x16, 5, 0x0102030405060708), 3)
    g["frame_nack"] = frame(0x21, struct.pack("<BBBH", 0x15, 1, 4, 401), 200)
    g["frame_device_info"] = frame(0x01, device_info(), 0)
    g["frame_sample"] = frame(0x02, SAMPLE, 42)
    g["frame_lever_arms"] = frame(0x03, lever_arms(), 11)
    g["frame_set_lever_arms"] = frame(0x12, lever_arms(), 12)
    g["frame_event"] = frame(0x04, struct.pack("<QHBBi", 987654321, 1, 1, 2, -5), 13)
    g["frame_log"] = frame(0x05, log_payload("imu B: bus error"), 14)
    g["hid_sample"] = hid_reports(0x01, g["frame_sample"])
    g["hid_set_config"] = hid_reports(0x02, g["frame_set_config"])
    sample_pkt = g["frame_sample"][2:]
    g["can_classic_sample_node5"] = can_train(sample_pkt, can_id(4, 5, True), False)
    g["can_fd_sample_node5"] = can_train(sample_pkt, can_id(4, 5, True), True)
    g["can_classic_ack_node5"] = can_train(g["frame_ack"][2:], can_id(2, 5, True), False)
    g["can_fd_set_lever_arms_node63"] = can_train(g["frame_set_lever_arms"][2:], can_id(1, 63, False), True)
    header_body = b"LEGCALRC" + struct.pack("<HHQBB", 1, 22 + 30 + 4, 1765584000000000, 1, 30) + device_info()
    g["rec_header"] = header_body + struct.pack("<I", crc32c(header_body))
    fr = g["frame_sample"]
    rec_body = struct.pack("<HQ", len(fr), 1500) + fr
    g["rec_record_sample"] = b"\x52\xEC" + rec_body + struct.pack("<I", crc32c(rec_body))
    with open(path, "w") as f:
        f.write("# generated by tests/data/make_proto_golden.py; do not edit by hand\n")
        for k, v in g.items():
            f.write(f"{k} {v.hex()}\n")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/proto_golden.txt")
