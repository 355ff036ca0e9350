#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""How many plumb gateways one mosquitto takes (bench/README.md "uplink").

Usage: broker_capacity.py PORT CA_FILE USER PASSWORD BROKER_PID [CONNECTIONS] [PUBLISHERS] [SECONDS]
Against a running mosquitto (TLS, password): opens CONNECTIONS idle MQTT 3.1.1 connections
over TLS (the default uplink: a few messages per ten minutes each) and reports the broker's
resident memory per connection; then PUBLISHERS connections publish QoS 1 messages of a
per-sample payload (230 bytes) at 8 per second each (8 sensors at 1 Hz, one message per
sample) for SECONDS and reports the broker's CPU per message (utime + stime of BROKER_PID).
One Python process makes the load: its own speed bounds the rates reached (reported).
"""
import os
import resource
import socket
import ssl
import struct
import sys
import time


def remaining_length(n):
    out = b""
    while True:
        byte, n = n % 128, n // 128
        out += bytes([byte | (0x80 if n else 0)])
        if not n:
            return out


def utf8(s):
    b = s.encode()
    return struct.pack("!H", len(b)) + b


def connect_packet(client_id, user, password, keepalive=600):
    var = utf8("MQTT") + bytes([4, 0xC2]) + struct.pack("!H", keepalive)
    payload = utf8(client_id) + utf8(user) + utf8(password)
    body = var + payload
    return bytes([0x10]) + remaining_length(len(body)) + body


def publish_packet(topic, mid, payload):
    body = utf8(topic) + struct.pack("!H", mid) + payload
    return bytes([0x32]) + remaining_length(len(body)) + body


def rss_kb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def cpu_s(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def open_connection(ctx, port, cid, user, password):
    raw = socket.create_connection(("127.0.0.1", port))
    s = ctx.wrap_socket(raw, server_hostname="127.0.0.1")
    s.sendall(connect_packet(cid, user, password))
    ack = s.recv(4)
    if len(ack) < 4 or ack[0] != 0x20 or ack[3] != 0:
        raise RuntimeError(f"CONNACK {ack!r}")
    return s


def main():
    port, ca, user, password, pid = int(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4], int(sys.argv[5])
    n_idle = int(sys.argv[6]) if len(sys.argv) > 6 else 500
    n_pub = int(sys.argv[7]) if len(sys.argv) > 7 else 50
    seconds = float(sys.argv[8]) if len(sys.argv) > 8 else 20
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    ctx = ssl.create_default_context(cafile=ca)
    rss0 = rss_kb(pid)
    idle = []
    t0 = time.monotonic()
    for i in range(n_idle):
        idle.append(open_connection(ctx, port, f"idle-{i}", user, password))
    t_conn = time.monotonic() - t0
    time.sleep(1)
    rss1 = rss_kb(pid)
    print(f"idle TLS connections: {n_idle} opened in {t_conn:.1f} s; broker RSS {rss0} -> {rss1} kB "
          f"= {(rss1 - rss0) / max(1, n_idle):.1f} kB per connection")
    pubs = [open_connection(ctx, port, f"pub-{i}", user, password) for i in range(n_pub)]
    for s in pubs:
        s.setblocking(False)
    payload = (b'{"tower":"bench","sensor":"s1","samples":[{"utc_ns":1798030000000000000,'
               b'"x_deg":0.050123,"y_deg":-0.030012,"xt_deg":0.150123,"yt_deg":-0.130012,'
               b'"tilt_deg":0.198765,"lean_azimuth_deg":135.25,"calibration_id":3,'
               b'"temperature_c":21.25,"quality":0}]}')
    period = 1.0 / 8
    sent = acked = 0
    c0 = cpu_s(pid)
    start = time.monotonic()
    next_tick = start
    mid = 0
    while time.monotonic() - start < seconds:
        now = time.monotonic()
        if now >= next_tick:
            next_tick += period
            for i, s in enumerate(pubs):
                mid = mid % 65535 + 1
                try:
                    s.sendall(publish_packet(f"plumb/v1/bench{i}/s1/samples", mid, payload))
                    sent += 1
                except (ssl.SSLWantWriteError, BlockingIOError):
                    pass
        for s in pubs:
            try:
                data = s.recv(65536)
                acked += len(data) // 4  # PUBACK: 4 bytes
            except (ssl.SSLWantReadError, BlockingIOError):
                pass
        time.sleep(0.001)
    elapsed = time.monotonic() - start
    c1 = cpu_s(pid)
    print(f"publishers: {n_pub} x 8 messages/s for {elapsed:.0f} s: {sent} sent ({sent / elapsed:.0f}/s), "
          f"{acked} acknowledged; broker CPU {c1 - c0:.2f} s = {100 * (c1 - c0) / elapsed:.1f} % of a core, "
          f"{1e6 * (c1 - c0) / max(1, acked):.1f} us per message")
    for s in idle + pubs:
        s.close()


if __name__ == "__main__":
    main()
