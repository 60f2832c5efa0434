"""A minimal client of the Foxglove WebSocket protocol v1 for tests.

The protocol's subprotocol name is ``foxglove.websocket.v1``; servers built on foxglove-sdk (0.30, the
bridge's library) accept only its new name ``foxglove.sdk.v1`` for the same protocol, so the client offers
both, the new name first.

JSON text frames: the server's ``serverInfo``, ``advertise`` ({channels: [{id, topic, encoding, schemaName,
schema, ...}]}), ``unadvertise``; the client's ``subscribe`` ({subscriptions: [{id, channelId}]}).
Binary frames from the server: opcode 0x01 (message data) = u8 opcode, u32 LE subscription id, u64 LE log
time (ns), then the message payload (here ROS 2 CDR).
"""

from __future__ import annotations

import json
import socket
import struct
import time
from typing import Any

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
OP_MESSAGE_DATA = 0x01


class FoxgloveClient:
    """One connection; :meth:`close_abruptly` drops the TCP connection without a closing handshake."""

    def __init__(self, url: str, timeout: float = 10.0) -> None:
        from websockets.sync.client import connect

        self.ws = connect(
            url, subprotocols=list(SUBPROTOCOLS), open_timeout=timeout, max_size=None
        ).__enter__()
        self.channels: dict[str, dict[str, Any]] = {}
        self.server_info: dict[str, Any] | None = None
        self._subs: dict[int, str] = {}
        self._next_id = 0

    def _handle_text(self, text: str) -> None:
        msg = json.loads(text)
        if msg.get("op") == "serverInfo":
            self.server_info = msg
        elif msg.get("op") == "advertise":
            for ch in msg["channels"]:
                self.channels[ch["topic"]] = ch
        elif msg.get("op") == "unadvertise":
            gone = set(msg["channelIds"])
            self.channels = {t: c for t, c in self.channels.items() if c["id"] not in gone}

    def poll(self, timeout: float) -> tuple[str, int, bytes] | None:
        """The next message data frame as (topic, log_time_ns, payload); text frames are handled on the way.
        None when nothing arrived within ``timeout`` s."""
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return None
            try:
                frame = self.ws.recv(timeout=left)
            except TimeoutError:
                return None
            if isinstance(frame, str):
                self._handle_text(frame)
                continue
            if frame[0] == OP_MESSAGE_DATA:
                sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                return self._subs.get(sub_id, ""), log_time, bytes(frame[13:])

    def wait_for_channel(self, topic: str, timeout: float) -> bool:
        """Read frames until ``topic`` is advertised (or ``timeout`` s pass)."""
        end = time.monotonic() + timeout
        while topic not in self.channels and time.monotonic() < end:
            try:
                frame = self.ws.recv(timeout=max(0.0, end - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(frame, str):
                self._handle_text(frame)
        return topic in self.channels

    def subscribe(self, topic: str) -> int:
        sub_id = self._next_id
        self._next_id += 1
        self._subs[sub_id] = topic
        request = {
            "op": "subscribe",
            "subscriptions": [{"id": sub_id, "channelId": self.channels[topic]["id"]}],
        }
        self.ws.send(json.dumps(request))
        return sub_id

    def close(self) -> None:
        self.ws.close()

    def close_abruptly(self) -> None:
        sock = self.ws.socket
        try:
            sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        sock.close()
