"""The ctypes mirrors match the Rust layout field by field (`mfnav types --json`)."""

import ctypes
import json
import subprocess

import pytest

from conftest import REPO, rust_bin
from mfnav_client import messages

PRIMITIVES = {
    "u32": ctypes.c_uint32,
    "u64": ctypes.c_uint64,
    "f32": ctypes.c_float,
    "f64": ctypes.c_double,
}


@pytest.fixture(scope="module")
def layouts():
    out = subprocess.run(
        [rust_bin("mfnav"), "types", "--json"],
        check=True, capture_output=True, text=True, cwd=REPO,
    ).stdout
    return {t["name"]: t for t in json.loads(out)}


def test_every_rust_type_has_a_mirror_and_back(layouts):
    mirrored = {t.__name__ for t in messages.ALL_TYPES}
    assert mirrored == set(layouts), (
        f"only in Rust: {set(layouts) - mirrored}; only in Python: {mirrored - set(layouts)}"
    )


def test_layout_json_file_matches_the_binary(layouts):
    shipped = json.loads((REPO / "ipc-types" / "layout.json").read_text())
    assert {t["name"]: t for t in shipped} == layouts


@pytest.mark.parametrize("cls", messages.ALL_TYPES, ids=lambda c: c.__name__)
def test_mirror_matches_rust_layout(layouts, cls):
    rust = layouts[cls.__name__]
    assert cls.type_name() == rust["type_name"]
    assert cls.TOPIC == rust["topic"]
    assert ctypes.sizeof(cls) == rust["size"]
    assert ctypes.alignment(cls) == rust["align"]
    assert [f[0] for f in cls._fields_] == [f["name"] for f in rust["fields"]]
    for (name, ty), f in zip(cls._fields_, rust["fields"]):
        desc = getattr(cls, name)
        assert desc.offset == f["offset"], f"{cls.__name__}.{name} offset"
        assert desc.size == f["size"], f"{cls.__name__}.{name} size"
        if issubclass(ty, ctypes.Array):
            elem, count = ty._type_, ty._length_
        else:
            elem, count = ty, 1
        assert count == f["count"], f"{cls.__name__}.{name} count"
        if f["element_type"] in PRIMITIVES:
            assert elem is PRIMITIVES[f["element_type"]], f"{cls.__name__}.{name} element type"
        else:
            assert elem.__name__ == f["element_type"], f"{cls.__name__}.{name} element type"
            assert elem.type_name() == layouts[f["element_type"]]["type_name"]


def test_raw_bytes_round_trip():
    m = messages.PoseEstimate()
    m.header.seq = 7
    m.pose.yaw = 1.25
    m.covariance[8] = 0.5
    back = messages.PoseEstimate.from_bytes(m.to_bytes())
    assert back.header.seq == 7 and back.pose.yaw == 1.25 and back.covariance[8] == 0.5
