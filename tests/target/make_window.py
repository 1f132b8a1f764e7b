#!/usr/bin/env python3
"""Converts a simulator recording (CSV) and its truth JSON into the compact window the Cortex-M4F test image
embeds (tests/data/target_window_20s_50hz.bin).

    legcal-lab simulate --type 0 --seed 3 --duration 20 --rate 50 --out W.csv --truth T.json
    tests/target/make_window.py W.csv T.json tests/data/target_window_20s_50hz.bin

Layout, little endian, all float32 unless noted (read by tests/target/src/window.hpp):
  header, 128 bytes:
     0  char[4]  magic "LCW1"
     4  u32      header size in bytes (128)
     8  u32      frame count
    12  u32      floats per frame (30)
    16  f32      sample rate in Hz (1 / median time step)
    20  u32      flags: bit 0 = orientation quaternions present
    24  f32[12]  truth lever arms l_mA, l_mB, l_nB, l_nC (metres; knee vectors under the hinge convention,
                 as the simulator's truth file gives them)
    72  f32[3]   truth knee axis in B
    84  f32[3]   truth knee axis in C
    96  f32[3]   truth hip flexion axis in B
   108  zero padding
  frames: for IMU A, B, C in turn: acc xyz (m/s^2), gyr xyz (rad/s), quat wxyz (R_GS, normalised in double
          first, as the host's to_frames does).
"""
import json
import math
import struct
import sys

HEADER_BYTES = 128
FLOATS_PER_FRAME = 30


def read_csv(path):
    """Header map (column name -> index) and rows of floats of a legcal CSV recording ('#' lines skipped)."""
    header = None
    rows = []
    with open(path, encoding="ascii") as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            fields = [x.strip() for x in line.split(",")]
            if header is None:
                header = {name: i for i, name in enumerate(fields)}
                continue
            rows.append([float(x) for x in fields])
    return header, rows


def median_rate_hz(header, rows):
    t = [r[header["t"]] for r in rows]
    dt = sorted(t[i + 1] - t[i] for i in range(len(t) - 1))
    return 1.0 / dt[len(dt) // 2]


def main(argv):
    if len(argv) != 4:
        sys.stderr.write("usage: make_window.py RECORDING.csv TRUTH.json OUT.bin\n")
        return 2
    csv_path, truth_path, out_path = argv[1:]
    header, rows = read_csv(csv_path)
    if header is None or not rows:
        sys.stderr.write("make_window.py: no header or no rows in %s\n" % csv_path)
        return 1
    has_quat = all(("%s_quat_w" % imu) in header for imu in "ABC")
    frames = bytearray()
    for r in rows:
        values = []
        for imu in "ABC":
            values += [r[header["%s_acc_%s" % (imu, a)]] for a in "xyz"]
            values += [r[header["%s_gyr_%s" % (imu, a)]] for a in "xyz"]
            if has_quat:
                q = [r[header["%s_quat_%s" % (imu, c)]] for c in "wxyz"]
                n = math.sqrt(sum(c * c for c in q))
                values += [c / n for c in q]
            else:
                values += [1.0, 0.0, 0.0, 0.0]
        frames += struct.pack("<%df" % FLOATS_PER_FRAME, *values)
    rate_hz = median_rate_hz(header, rows)

    with open(truth_path, encoding="utf-8") as f:
        truth = json.load(f)
    lever = [v for key in ("l_mA", "l_mB", "l_nB", "l_nC") for v in truth[key]]
    axes = [v for key in ("knee_axis_B", "knee_axis_C", "hip_axis_B") for v in truth[key]]
    head = struct.pack("<4sIIIfI", b"LCW1", HEADER_BYTES, len(rows), FLOATS_PER_FRAME, rate_hz, 1 if has_quat else 0)
    head += struct.pack("<12f", *lever) + struct.pack("<9f", *axes)
    head += bytes(HEADER_BYTES - len(head))
    with open(out_path, "wb") as f:
        f.write(head + frames)
    print("wrote %s: %d frames at %.6g Hz, %d bytes" % (out_path, len(rows), rate_hz, len(head) + len(frames)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
