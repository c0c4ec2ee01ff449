"""A minimal Foxglove WebSocket protocol client, written from the protocol's
specification (github.com/foxglove/ws-protocol, docs/spec.md) to check
`mfnav view` independently of the Rust SDK that serves it.

Only what a viewer needs: the handshake (subprotocol ``foxglove.sdk.v1``),
``serverInfo`` and ``advertise`` (text frames, JSON), ``subscribe``, and
"Message Data" binary frames (opcode 0x01: uint32 subscription id, uint64
log time in nanoseconds, then the message, all little-endian). Protobuf
channels carry their schema as a base64 ``FileDescriptorSet``, which is
decoded with the ``protobuf`` package's dynamic message factory.
"""

import base64
import json
import struct
import time

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
OP_MESSAGE_DATA = 0x01


class Channel:
    def __init__(self, adv):
        self.id = adv["id"]
        self.topic = adv["topic"]
        self.encoding = adv["encoding"]
        self.schema_name = adv["schemaName"]
        self.schema_encoding = adv.get("schemaEncoding")
        self._schema = adv["schema"]
        self._cls = None

    def decode(self, payload):
        """The message as a protobuf object or a JSON value."""
        if self.encoding == "json":
            return json.loads(payload)
        if self.encoding != "protobuf":
            raise ValueError(f"{self.topic}: cannot decode encoding {self.encoding!r}")
        if self._cls is None:
            fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(self._schema))
            pool = descriptor_pool.DescriptorPool()
            for f in fds.file:
                pool.Add(f)
            desc = pool.FindMessageTypeByName(self.schema_name)
            self._cls = message_factory.GetMessageClass(desc)
        return self._cls.FromString(payload)


class FoxgloveClient:
    """A connection to a Foxglove WebSocket server."""

    def __init__(self, url, open_timeout=10.0):
        self._connection = connect(url, subprotocols=[SUBPROTOCOL], max_size=None,
                                   open_timeout=open_timeout)
        self.ws = self._connection.__enter__()
        self.subprotocol = self.ws.subprotocol
        self.server_info = None
        self.channels = {}
        self._subs = {}
        self._next_sub = 1

    def close(self):
        self._connection.__exit__(None, None, None)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _handle_text(self, text):
        msg = json.loads(text)
        op = msg.get("op")
        if op == "serverInfo":
            self.server_info = msg
        elif op == "advertise":
            for adv in msg["channels"]:
                self.channels[adv["id"]] = Channel(adv)
        elif op == "unadvertise":
            for cid in msg["channelIds"]:
                self.channels.pop(cid, None)
        return msg

    def wait_for_channels(self, topics, timeout):
        """Reads until every topic in ``topics`` is advertised."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            have = {c.topic for c in self.channels.values()}
            if set(topics) <= have:
                return
            self.recv(max(0.01, end - time.monotonic()))
        have = sorted(c.topic for c in self.channels.values())
        raise TimeoutError(f"not advertised within {timeout} s: {sorted(set(topics) - set(have))}")

    def subscribe(self, topics):
        """Subscribes to the advertised channels of ``topics``."""
        subs = []
        for c in self.channels.values():
            if c.topic in topics:
                sid = self._next_sub
                self._next_sub += 1
                self._subs[sid] = c
                subs.append({"id": sid, "channelId": c.id})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def recv(self, timeout):
        """One frame: ``("text", dict)``, ``("message", channel, log_time_ns,
        payload)``, ``("binary", opcode)`` for other binary frames, or None on
        timeout."""
        try:
            frame = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return None
        if isinstance(frame, str):
            return ("text", self._handle_text(frame))
        opcode = frame[0]
        if opcode == OP_MESSAGE_DATA:
            sid, log_time = struct.unpack_from("<IQ", frame, 1)
            return ("message", self._subs[sid], log_time, frame[13:])
        return ("binary", opcode)
