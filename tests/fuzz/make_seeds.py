#!/usr/bin/env python3
"""Writes the seed corpora of tests/fuzz/corpus/<target>/ from tests/data/proto_golden.txt (valid inputs in each
target's input format; the fuzzers mutate from there). Rerun after the golden file changes."""
import os
import struct
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
golden = {}
for line in open(os.path.join(ROOT, "tests/data/proto_golden.txt")):
    if line.startswith("#") or not line.strip():
        continue
    k, v = line.split()
    golden[k] = bytes.fromhex(v)


def write(target, name, data):
    d = os.path.join(ROOT, "tests/fuzz/corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def hid_input(reports):
    return b"".join(bytes([64]) + reports[i:i + 64] for i in range(0, len(reports), 64))


def frame_reports(fr, rid=1):
    out = b""
    for i in range(0, len(fr), 62):
        part = fr[i:i + 62]
        out += bytes([rid, len(part)]) + part + bytes(62 - len(part))
    return out


write("fuzz_hid_report", "sample", hid_input(golden["hid_sample"]))
frames = [v for k, v in golden.items() if k.startswith("frame_")]
write("fuzz_hid_report", "all_messages", hid_input(b"".join(frame_reports(f) for f in frames)))
write("fuzz_hid_report", "wrong_id", hid_input(golden["hid_set_config"]))


def can_input(train, fd):
    out, pos = b"", 0
    while pos < len(train):
        cid, n = struct.unpack_from("<HB", train, pos)
        out += struct.pack("<HBB", cid, 1 if fd else 0, n) + train[pos + 3:pos + 3 + n]
        pos += 3 + n
    return out


write("fuzz_can_reassembly", "classic_sample", can_input(golden["can_classic_sample_node5"], False))
write("fuzz_can_reassembly", "fd_sample", can_input(golden["can_fd_sample_node5"], True))
write("fuzz_can_reassembly", "classic_ack", can_input(golden["can_classic_ack_node5"], False))
write("fuzz_can_reassembly", "fd_set_lever_arms", can_input(golden["can_fd_set_lever_arms_node63"], True))
mixed = can_input(golden["can_classic_ack_node5"], False) + can_input(golden["can_fd_sample_node5"], True)
write("fuzz_can_reassembly", "mixed", mixed)

sys.dont_write_bytecode = True  # no __pycache__ in tests/data
sys.path.insert(0, os.path.join(ROOT, "tests/data"))
from make_proto_golden import crc32c  # noqa: E402


def record(t_us, fr):
    body = struct.pack("<HQ", len(fr), t_us) + fr
    return b"\x52\xEC" + body + struct.pack("<I", crc32c(body))


rec = golden["rec_header"] + golden["rec_record_sample"] * 3
write("fuzz_recording_reader", "log_event_sample",
      golden["rec_header"] + record(0, golden["frame_log"]) + record(5, golden["frame_event"]) +
      golden["rec_record_sample"])
write("fuzz_recording_reader", "three_samples", rec)
write("fuzz_recording_reader", "truncated_tail", rec[:-40])
write("fuzz_recording_reader", "header_only", golden["rec_header"])

header = "t," + ",".join(f"A_{g}_{a}" for g in ("acc", "gyr") for a in "xyz")
quat = ",".join(f"B_{g}_{a}" for g in ("acc", "gyr") for a in "xyz") + ",B_quat_w,B_quat_x,B_quat_y,B_quat_z"
write("fuzz_csv_reader", "a_only", (f"# seed\n{header}\n0,0,0,9.81,0.1,0.2,0.3\n0.01,0.1,0,9.8,0.1,0.2,0.3\n").encode())
write("fuzz_csv_reader", "b_quat",
      (f"t,{quat}\n0,1,2,3,4,5,6,1,0,0,0\n0.5,1,2,3,4,5,6,0.70710678,0.70710678,0,0\n").encode())
write("fuzz_csv_reader", "bad_row", (f"{header}\n0,0,0,9.81,0.1,0.2\n").encode())

# Control API lines (host/daemon/README.md), valid and each kind of rejection, one per file.
requests = {
    "version": '{"cmd":"version"}',
    "calibrate": '{"id":7,"cmd":"calibrate","device":"cafe0001","window_s":20,"push":true,"follow":true}',
    "record": '{"id":"r1","cmd":"record","device":"cafe0001","duration_s":30}',
    "push": '{"cmd":"push","device":"cafe0001","follow":false}',
    "duplicate_key": '{"cmd":"status","cmd":"status"}',
    "nested": '{"cmd":"show","device":{"a":[1,2,{"b":null}]}}',
    "out_of_range": '{"cmd":"calibrate","window_s":1e400}',
    "not_object": '[1,"cmd",true]',
}
for name, line in requests.items():
    write("fuzz_control_request", name, (line + "\n").encode())

# Dashboard write actions: the action byte (0 calibrate, 1 push, 2 cancel, 3 an unknown one) and the POST body.
actions = {
    "calibrate_empty": b"\x00",
    "calibrate_body": b'\x00{"window_s":20,"push":false}',
    "calibrate_follow": b'\x00{"follow":true}',
    "push_key": b'\x01{"window_s":20}',
    "cancel_duplicate": b'\x02{"a":1,"a":2}',
    "unknown_action": b"\x03",
}
for name, data in actions.items():
    write("fuzz_http_action", name, data)

# Config files: the shipped example, and one with every kind of value.
with open(os.path.join(ROOT, "host/daemon/dist/legcald.conf"), "rb") as f:
    write("fuzz_daemon_config", "dist_example", f.read())
write("fuzz_daemon_config", "all_kinds",
      b"# comment\ncontrol_socket = /tmp/x.sock\nsocket_mode = 0640\nusb_vid = 1209\ncan_interfaces = can0, vcan1\n"
      b"can_fd = false\nwindow_s = 12.5\nmax_window_s = 40\nexcitation_target = 0.6\nhid_backend = libusb\n"
      b"sim_dir = off\nlog_level = debug\nhistory_limit = 50\n")
write("fuzz_daemon_config", "bad_line", b"usb = yes\nwindow_s = 700\nnot a key value\n")
write("fuzz_daemon_config", "http", b"http = 9100\nsim_dir = off\n")
write("fuzz_daemon_config", "http_v6", b"http = [::1]:0\n")

# The hub's command path (fuzz_hub_commands.cpp): steps of a tag byte and its data. 0x40: a packet (id, version,
# seq, length, payload) straight to the hub; 0x00: one raw HID OUT report; 0x80 | n: n + 1 sample instants.
def packet_step(fr):
    n, mid, ver, seq = fr[2], fr[3], fr[4], fr[5]
    return bytes([0x40, mid, ver, seq, n]) + fr[6:6 + n]


def ticks(n):
    return bytes([0x80 | (n - 1)])


session = ["frame_get_device_info", "frame_start_stream", None, "frame_set_lever_arms", "frame_get_lever_arms",
           "frame_set_config", "frame_time_sync", "frame_recalibrate", None, "frame_stop_stream",
           "frame_reset_factory"]
write("fuzz_hub_commands", "session_packets",
      b"".join(ticks(40) if k is None else packet_step(golden[k]) for k in session))
write("fuzz_hub_commands", "session_reports",
      b"".join(ticks(40) if k is None else
               b"".join(b"\x00" + frame_reports(golden[k], 2)[i:i + 64]
                        for i in range(0, len(frame_reports(golden[k], 2)), 64)) for k in session))
# The same SetLeverArms with l_mA's x at 0.9 m: outside the bounds, to be Nacked without a store.
far = bytearray(golden["frame_set_lever_arms"])
struct.pack_into("<f", far, 6 + 13, 0.9)
write("fuzz_hub_commands", "out_of_bounds", packet_step(bytes(far)) + packet_step(golden["frame_get_lever_arms"]))

# The hidraw bus scan (fuzz_hidraw_sysfs.cpp): a length byte, that much uevent text, then a report descriptor.
def hidraw_input(uevent, descriptor):
    return bytes([len(uevent)]) + uevent + descriptor


hub_descriptor = bytes.fromhex("0600ff0901a101")  # the opening of proto::kHidReportDescriptor
write("fuzz_hidraw_sysfs", "hub",
      hidraw_input(b"DRIVER=hid-generic\nHID_ID=0003:00001209:0000CA1B\nHID_NAME=legcal hub\n"
                   b"HID_PHYS=usb-dummy_hcd.0-1/input0\nHID_UNIQ=LC-0042\n", hub_descriptor))
write("fuzz_hidraw_sysfs", "mouse_long_item",
      hidraw_input(b"HID_ID=0005:0000045E:000002E0\nHID_UNIQ=\n", bytes.fromhex("fe0210aabb0701000000050109")))


# x-io CSV files (fuzz_xio_csv: first byte = kind 0 Inertial, 1 Quaternion, 2 Magnetometer), in the export's format.
def xio(kind, header, row):
    lines = [header] + [row(i) for i in range(12)]
    return bytes([kind]) + ("\n".join(lines) + "\n").encode()


write("fuzz_xio_csv", "inertial", xio(0, "Timestamp (us),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),"
                                         "Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)",
                                      lambda i: "%d,%.6f,0.098998,0.132726,-0.462357,-0.411200,0.787104"
                                                % (917419171 + 20035 * i, 0.1 * i)))
write("fuzz_xio_csv", "quaternion", xio(1, "Timestamp (us),W,X,Y,Z",
                                        lambda i: "%d,0.873539,-0.292937,0.141225,0.362515" % (917419171 + 20035 * i)))
write("fuzz_xio_csv", "magnetometer", xio(2, "Timestamp (us),X (a.u.),Y (a.u.),Z (a.u.)",
                                          lambda i: "%d,0.698598,0.173327,-0.789178" % (917437796 + 49961 * i)))

# The qmt reader's arrays (fuzz_qmt_arrays): n samples, then per array (t, then acc, gyr, quat of hip,
# upper_leg_left, lower_leg_left, upper_leg_right, lower_leg_right) a shape byte (0 = the right shape with a
# generated t and unit quaternions) and, for acc and gyr, int16 values / 256.
def qmt_seed(n, quat_raw=False):
    out = bytes([n, 0])  # n; t well formed
    for seg in range(5):
        for field in range(3):
            if field == 2:
                out += bytes([4 if quat_raw else 0])
                if quat_raw:
                    out += b"".join(struct.pack("<h", 256 if c == 0 else 0) for c in range(4) for _ in range(n))
                continue
            out += bytes([0])
            out += b"".join(struct.pack("<h", int(256 * (9.81 if (field == 0 and c == 2) else 0.5 * ((i + seg) % 7 - 3))))
                            for c in range(3) for i in range(n))
    return out + bytes([1]) + struct.pack("<hh", 256, 2560)


write("fuzz_qmt_arrays", "forty_samples", qmt_seed(40))
write("fuzz_qmt_arrays", "raw_quaternions", qmt_seed(20, True))
