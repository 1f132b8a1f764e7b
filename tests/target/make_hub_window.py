#!/usr/bin/env python3
"""Converts a simulator recording (CSV with acc, gyr and mag of A, B, C) into the raw-sample window the hub
firmware image replays as three ICM-20948s (tests/data/hub_window_34s_100hz.bin): chip counts, as the driver
reads them from the registers, so the image runs the whole hub path from scaled samples on.

    legcal-lab simulate --type 1 --seed 21 --duration 34 --rate 100 --noise mems --no-orientation \\
        --out W.csv --truth T.json
    tests/target/make_hub_window.py W.csv T.json tests/data/hub_window_34s_100hz.bin

Layout, little endian (read by firmware/sensing/include/legcal/firmware/sensing/replay_imu.hpp):
  header, 128 bytes:
     0  char[4]  magic "LCH1"
     4  u32      header size in bytes (128)
     8  u32      sample count
    12  u32      sample rate in Hz
    16  f32      acc scale, m/s^2 per count  (ICM-20948 +-16 g: g / 2048)
    20  f32      gyro scale, rad/s per count (+-2000 dps: 1 / 16.4 dps)
    24  f32      mag scale, uT per count     (AK09916: 0.15)
    28  f32[12]  truth lever arms l_mA, l_mB, l_nB, l_nC (m; knee vectors under the hinge convention)
    76  zero padding
  samples: for each instant, for IMU A, B, C: acc xyz, gyr xyz, mag xyz as int16 counts (54 bytes an instant).
"""
import json
import math
import os
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from make_window import median_rate_hz, read_csv  # noqa: E402  (the same CSV reading as the test-image window)

HEADER_BYTES = 128
G = 9.80665
ACC_SCALE = G / 2048.0
GYR_SCALE = math.radians(1.0 / 16.4)
MAG_SCALE = 0.15


def counts(value, scale):
    c = int(round(value / scale))
    return max(-32768, min(32767, c))


def main(argv):
    if len(argv) != 4:
        sys.stderr.write("usage: make_hub_window.py RECORDING.csv TRUTH.json OUT.bin\n")
        return 2
    csv_path, truth_path, out_path = argv[1:]
    header, rows = read_csv(csv_path)
    if header is None or not rows:
        sys.stderr.write("make_hub_window.py: no header or no rows in %s\n" % csv_path)
        return 1
    rate_hz = int(round(median_rate_hz(header, rows)))
    samples = bytearray()
    for r in rows:
        values = []
        for imu in "ABC":
            values += [counts(r[header["%s_acc_%s" % (imu, a)]], ACC_SCALE) for a in "xyz"]
            values += [counts(r[header["%s_gyr_%s" % (imu, a)]], GYR_SCALE) for a in "xyz"]
            values += [counts(r[header["%s_mag_%s" % (imu, a)]], MAG_SCALE) for a in "xyz"]
        samples += struct.pack("<27h", *values)
    with open(truth_path, encoding="utf-8") as f:
        truth = json.load(f)
    lever = [v for key in ("l_mA", "l_mB", "l_nB", "l_nC") for v in truth[key]]
    head = struct.pack("<4sIIIfff", b"LCH1", HEADER_BYTES, len(rows), rate_hz, ACC_SCALE, GYR_SCALE, MAG_SCALE)
    head += struct.pack("<12f", *lever)
    head += bytes(HEADER_BYTES - len(head))
    with open(out_path, "wb") as f:
        f.write(head + samples)
    print("wrote %s: %d samples at %d Hz, %d bytes" % (out_path, len(rows), rate_hz, len(head) + len(samples)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
