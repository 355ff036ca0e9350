#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Splits the uplink's traffic into its bursts and prices a day of them (bench/uplink).

Usage: wire_bursts.py SERIES PUBLISH_INTERVAL_S KEEPALIVE_S
SERIES has one line per second, "elapsed_s up_bytes down_bytes up_segments down_segments",
the running totals of wire_proxy.py. Traffic comes in bursts (a batch of messages with its
PUBACKs, or a keep-alive: PINGREQ, PINGRESP and their ACKs) separated by silence; a burst is
the run of seconds whose totals moved, joined across gaps of at most 2 quiet seconds (the
delayed ACKs). Bursts are priced on the wire as their TCP payload plus 52 bytes a segment
(IPv4 20 + TCP 20 + the 12-byte timestamp option Linux sends on every segment,
docs/uplink.md §8). A day is 86,400 / PUBLISH_INTERVAL_S batch periods (the window's traffic
other than keep-alives, per rollup batch in it) plus 86,400 / KEEPALIVE_S keep-alives (an
upper bound: a batch within a keep-alive period replaces that period's PINGREQ).
"""
import sys

HEADER_BYTES = 52
MONTH_DAYS = 30.44


def main():
    series, interval_s, keepalive_s = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    rows = [tuple(float(v) for v in line.split()) for line in open(series, encoding="utf-8")
            if line.strip()]
    bursts, current, quiet = [], None, 0
    for prev, row in zip(rows, rows[1:]):
        d = [b - a for a, b in zip(prev[1:], row[1:])]
        if any(d):
            if current is None:
                current = [row[0], 0, 0, 0, 0]
            current[1:] = [c + x for c, x in zip(current[1:], d)]
            quiet = 0
        elif current is not None:
            quiet += 1
            if quiet > 2:
                bursts.append(current)
                current, quiet = None, 0
    if current is not None:
        bursts.append(current)
    # A keep-alive is PINGREQ + PINGRESP (two TLS records of 24 bytes, MQTT 3.1.1 §3.12-3.13)
    # with their ACKs: a burst of at most 100 bytes. A rollup batch is the big burst (more than
    # 4,000 bytes). Everything else (the tower message of the batch, which goes out in its own
    # burst when its rows have settled, and event messages) is counted with the batches.
    keepalives = [b for b in bursts if b[1] + b[2] <= 100]
    batches = [b for b in bursts if b[1] + b[2] > 4000]
    others = [b for b in bursts if 100 < b[1] + b[2] <= 4000]

    def wire(items):
        payload = sum(b[1] + b[2] for b in items)
        segs = sum(b[3] + b[4] for b in items)
        return payload, segs, payload + HEADER_BYTES * segs

    for name, items in (("rollup batches", batches), ("keep-alives", keepalives),
                        ("other bursts (tower, events)", others)):
        payload, segs, total = wire(items)
        at = ", ".join(f"{b[0]:.0f}" for b in items[:16])
        print(f"  {name}: {len(items)} (at {at} s): {payload:,.0f} bytes of TCP payload + "
              f"{segs:.0f} segments x {HEADER_BYTES} = {total:,.0f} bytes on the wire")
    if not batches or not keepalives:
        print("  per day: the window needs a batch and a keep-alive")
        return
    bp, bs, bt = wire(batches + others)
    kp, ks, kt = wire(keepalives)
    n, k = len(batches), len(keepalives)
    per_batch, per_ping = bt / n, kt / k
    day = 86400 / interval_s * per_batch + 86400 / keepalive_s * per_ping
    day_payload = 86400 / interval_s * bp / n + 86400 / keepalive_s * kp / k
    print(f"  per batch period (its rollups, tower and events): {bp / n:,.0f} bytes + "
          f"{bs / n:.1f} segments = {per_batch:,.0f} bytes on the wire; per keep-alive "
          f"{kp / k:,.0f} + {ks / k:.1f} segments = {per_ping:,.0f}")
    print(f"  per day ({86400 / interval_s:.0f} batches + {86400 / keepalive_s:.0f} keep-alives, "
          f"as if no batch replaced a PINGREQ): {day_payload / 1e6:.3f} MB of TCP payload = "
          f"{day_payload * MONTH_DAYS / 1e6:.1f} MB a month; with the IP and TCP headers "
          f"{day / 1e6:.3f} MB = {day * MONTH_DAYS / 1e6:.1f} MB a month ({MONTH_DAYS} days)")


if __name__ == "__main__":
    main()
