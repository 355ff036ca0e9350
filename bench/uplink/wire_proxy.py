#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""TCP relay that counts the bytes and segments of every connection through it (bench/uplink).

Usage: wire_proxy.py LISTEN_PORT TARGET_PORT REPORT_FILE
Relays 127.0.0.1:LISTEN_PORT to 127.0.0.1:TARGET_PORT and rewrites REPORT_FILE every second
with one JSON object: {"connections", "up_bytes", "down_bytes", "up_segments",
"down_segments", "elapsed_s"} (up: client to broker). The bytes are TCP payload (MQTT and
TLS). The segments are the kernel's own counts for the client's connection (TCP_INFO
tcpi_segs_in / tcpi_segs_out, every segment: data, pure ACKs, SYN and FIN), so that the
IP and TCP headers on the wire are measured, not estimated (docs/uplink.md §8). The
listening socket advertises an MSS of 1460 (TCP_MAXSEG), as on an Ethernet-sized path of
1500 bytes, so that a message longer than 1448 bytes (1460 less the timestamp option) is
several segments, as it would be there, and not one 64 KiB loopback segment.
"""
import json
import os
import selectors
import socket
import struct
import sys
import time

# struct tcp_info (linux/tcp.h): __u32 tcpi_segs_out, tcpi_segs_in at byte offset 136, after
# 8 bytes of __u8 fields, 24 __u32 (rto .. total_retrans) and 4 __u64 (pacing_rate ..
# bytes_received).
TCP_INFO_SEGS_OFFSET = 136
ETHERNET_PATH_MSS = 1460


def segments(sock):
    """(segments received, segments sent) of sock, from the kernel."""
    info = sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_INFO, 256)
    segs_out, segs_in = struct.unpack_from("=II", info, TCP_INFO_SEGS_OFFSET)
    return segs_in, segs_out


def main():
    listen_port, target_port, report = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    sel = selectors.DefaultSelector()
    server = socket.socket()
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.setsockopt(socket.IPPROTO_TCP, socket.TCP_MAXSEG, ETHERNET_PATH_MSS)
    server.bind(("127.0.0.1", listen_port))
    server.listen(16)
    sel.register(server, selectors.EVENT_READ, None)
    totals = {"connections": 0, "up_bytes": 0, "down_bytes": 0}
    closed_segments = [0, 0]  # (up, down) of the client connections already closed
    clients = set()
    start = time.monotonic()
    last = 0.0
    while True:
        for key, _ in sel.select(timeout=0.5):
            if key.data is None:
                client, _ = server.accept()
                try:
                    upstream = socket.create_connection(("127.0.0.1", target_port))
                except OSError:
                    client.close()
                    continue
                totals["connections"] += 1
                clients.add(client)
                sel.register(client, selectors.EVENT_READ, (upstream, "up_bytes"))
                sel.register(upstream, selectors.EVENT_READ, (client, "down_bytes"))
                continue
            peer, direction = key.data
            try:
                data = key.fileobj.recv(65536)
            except OSError:
                data = b""
            if not data:
                for s in (key.fileobj, peer):
                    if s in clients:
                        up, down = segments(s)
                        closed_segments[0] += up
                        closed_segments[1] += down
                        clients.discard(s)
                    try:
                        sel.unregister(s)
                    except (KeyError, ValueError):
                        pass
                    s.close()
                continue
            totals[direction] += len(data)
            peer.sendall(data)
        now = time.monotonic()
        if now - last >= 1.0:
            last = now
            up, down = closed_segments
            for c in clients:
                u, d = segments(c)
                up += u
                down += d
            with open(report + ".tmp", "w", encoding="utf-8") as f:
                json.dump(dict(totals, up_segments=up, down_segments=down, elapsed_s=now - start), f)
            os.replace(report + ".tmp", report)


if __name__ == "__main__":
    main()
