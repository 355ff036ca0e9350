#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""TCP relay that counts the bytes of every connection through it (bench/uplink).

Usage: wire_proxy.py LISTEN_PORT TARGET_PORT REPORT_FILE
Relays 127.0.0.1:LISTEN_PORT to 127.0.0.1:TARGET_PORT and rewrites REPORT_FILE every second
with one JSON object: {"connections", "up_bytes", "down_bytes", "elapsed_s"} (up: client to
broker). These are TCP payload bytes: MQTT and TLS, not the TCP/IP headers.
"""
import json
import selectors
import socket
import sys
import time


def main():
    listen_port, target_port, report = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    sel = selectors.DefaultSelector()
    server = socket.socket()
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", listen_port))
    server.listen(16)
    sel.register(server, selectors.EVENT_READ, None)
    totals = {"connections": 0, "up_bytes": 0, "down_bytes": 0}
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
            with open(report + ".tmp", "w", encoding="utf-8") as f:
                json.dump(dict(totals, elapsed_s=now - start), f)
            import os
            os.replace(report + ".tmp", report)


if __name__ == "__main__":
    main()
