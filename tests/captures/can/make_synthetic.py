#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
# Writes the synthetic candump -l captures of this folder from devices.md §3/§4 layouts.
# Independent of plumb's C++ codecs on purpose. No hardware capture exists yet: replace these
# with real ones (same header) when a CiA 410 / J1939 sensor is on a bench.
import struct

T0_US = 1765500000 * 1000000

def line(t_us, cid, data, ext=False):
    ident = f"{cid:08X}" if ext else f"{cid:03X}"
    return f"({t_us // 1000000}.{t_us % 1000000:06d}) can0 {ident}#{data.hex().upper()}"

def cia410():
    node, res_mdeg = 5, 10  # 0x6000 = 10 -> 0.01 deg
    out = ["# Device: CiA 410 inclinometer, node 5, resolution 0x6000 = 10 (0.01 deg)",
           "# Bus: CAN 250 kbit/s, CANopen, SYNC producer = plumb",
           "# Date: synthetic",
           "# Source: synthetic (tests/captures/can/make_synthetic.py from devices.md §3)"]
    t = T0_US
    out.append(line(t, 0x700 + node, bytes([0x00]))); t += 10000            # boot-up
    out.append(line(t, 0x600 + node, bytes([0x40, 0x00, 0x60, 0, 0, 0, 0, 0]))); t += 1000
    out.append(line(t, 0x580 + node, bytes([0x4B, 0x00, 0x60, 0]) + struct.pack("<I", res_mdeg))); t += 1000
    out.append(line(t, 0x000, bytes([0x01, node]))); t += 10000             # NMT start
    out.append(line(t, 0x700 + node, bytes([0x05]))); t += 10000            # operational
    slopes = [(12.34, -5.67), (12.35, -5.66), (-0.01, 0.00), (327.67, -327.68), (0.5, 0.25)]
    for k, (x, y) in enumerate(slopes):
        out.append(line(t, 0x080, b"")); t += 1000                       # SYNC
        xi, yi = round(x * 1000 / res_mdeg), round(y * 1000 / res_mdeg)
        out.append(line(t, 0x180 + node, struct.pack("<hh", xi, yi))); t += 99000
        if k == 2:  # a foreign node's TPDO and an EMCY of node 5 between readings
            out.append(line(t, 0x180 + 6, struct.pack("<hh", 999, 999))); t += 1000
            out.append(line(t, 0x080 + node, bytes([0x00, 0x50, 0x81, 0, 0, 0, 0, 0]))); t += 1000
    return out

def j1939():
    out = ["# Device: J1939 slope sensors, SSI from SA 0x80, SSI2 from SA 0x81; SA 0x90 foreign",
           "# Bus: CAN 250 kbit/s, J1939, 10 ms repeat",
           "# Date: synthetic",
           "# Source: synthetic (tests/captures/can/make_synthetic.py from devices.md §4)"]
    t = T0_US
    for k in range(30):  # 300 ms: three 100 ms output periods
        d = 0.01 if k % 2 == 0 else -0.01
        pitch, roll = 1.0 + d + (0.1 if k >= 20 else 0.0), -2.5 - d
        p = round((pitch + 64) / 0.002); r = round((roll + 64) / 0.002)
        ssi = struct.pack("<HHH", p, r, 32000) + bytes([0x00, 0x04])
        if k == 25:
            ssi = b"\xFF\xFF\xFF\xFF\xFF\xFF\x00\x04"  # not available: skipped
        out.append(line(t, 0x0CF01380, ssi, True)); t += 2000
        p2 = round((pitch + 250) * 32768); r2 = round((roll + 250) * 32768)
        out.append(line(t, 0x0CF02981, p2.to_bytes(3, "little") + r2.to_bytes(3, "little") + b"\x00\x04", True)); t += 2000
        out.append(line(t, 0x18F01390, struct.pack("<HHH", 1, 1, 1) + b"\x00\x00", True)); t += 6000  # SA 0x90
    return out

for name, lines in (("cia410_node5_sync.log", cia410()), ("j1939_ssi_ssi2.log", j1939())):
    with open(name, "w") as f:
        f.write("\n".join(lines) + "\n")
