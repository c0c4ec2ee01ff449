"""What the mfnav bridge (``mfnav bridge``) sends over Zenoh, for Python
processes on another host.

Each sample of a topic is published under the key ``mfnav/<namespace>/<topic>``;
its payload is the message's bytes exactly as in shared memory (so the
mirrors of :mod:`mfnav_client.messages` read it with ``from_bytes``), and its
attachment is a type tag ``<type name>;<size>;<layout fingerprint>``. The
fingerprint is the Rust bridge's (``clients/bridge/src/wire.rs``): 64-bit
FNV-1a over every field's name, offset, size, count and element type,
recursively through nested structs. A sample whose tag is not the mirror's
was built against another layout and must be refused.

No Zenoh import here: the functions work on bytes, so the package keeps
iceoryx2 as its only dependency; ``examples/zenoh_poses.py`` shows the
``eclipse-zenoh`` side.
"""

import ctypes

KEY_ROOT = "mfnav"

_FNV_OFFSET = 0xCBF29CE484222325
_FNV_PRIME = 0x100000001B3
_MASK = (1 << 64) - 1

_PRIMITIVES = {
    ctypes.c_uint32: "u32",
    ctypes.c_uint64: "u64",
    ctypes.c_float: "f32",
    ctypes.c_double: "f64",
}


def key_expr(namespace: str, topic: str) -> str:
    """The Zenoh key of ``topic`` in ``namespace``."""
    return f"{KEY_ROOT}/{namespace}/{topic}"


class _Fnv1a:
    def __init__(self):
        self.h = _FNV_OFFSET

    def write(self, data: bytes):
        h = self.h
        for b in data:
            h = ((h ^ b) * _FNV_PRIME) & _MASK
        # The separator the Rust side writes after every item.
        self.h = ((h ^ 0xFF) * _FNV_PRIME) & _MASK

    def write_u64(self, n: int):
        self.write(int(n).to_bytes(8, "little"))


def _element(ty):
    """(element type, count) of a ctypes field type."""
    if issubclass(ty, ctypes.Array):
        return ty._type_, ty._length_
    return ty, 1


def _element_name(ty) -> str:
    if ty in _PRIMITIVES:
        return _PRIMITIVES[ty]
    return ty.__name__


def _hash_layout(cls, h: _Fnv1a):
    h.write(cls.type_name().encode())
    h.write_u64(ctypes.sizeof(cls))
    h.write_u64(ctypes.alignment(cls))
    for name, ty in cls._fields_:
        elem, count = _element(ty)
        h.write(name.encode())
        h.write_u64(getattr(cls, name).offset)
        h.write_u64(ctypes.sizeof(ty))
        h.write_u64(count)
        h.write(_element_name(elem).encode())
        if elem not in _PRIMITIVES:
            _hash_layout(elem, h)


def layout_fingerprint(cls) -> int:
    """The layout fingerprint of a message mirror, as the Rust bridge computes it."""
    h = _Fnv1a()
    _hash_layout(cls, h)
    return h.h


def type_tag(cls) -> str:
    """The tag a bridge attaches to samples of ``cls``."""
    return f"{cls.type_name()};{ctypes.sizeof(cls)};{layout_fingerprint(cls):016x}"


class TagMismatch(ValueError):
    """A sample's tag (or length) is not the mirror's."""


def decode(cls, payload: bytes, attachment):
    """The message of a bridged sample, after checking its tag and length;
    raises :class:`TagMismatch` naming both tags otherwise."""
    expected = type_tag(cls)
    if attachment is None:
        raise TagMismatch(f"no type tag (not sent by an mfnav bridge?); expected {expected}")
    found = bytes(attachment).decode("utf-8", "replace")
    if found != expected:
        raise TagMismatch(f"the sender has {found}, this mirror {expected}")
    if len(payload) != ctypes.sizeof(cls):
        raise TagMismatch(
            f"{cls.type_name()}: the payload has {len(payload)} bytes, expected {ctypes.sizeof(cls)}"
        )
    return cls.from_bytes(bytes(payload))
