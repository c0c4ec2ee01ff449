"""A recording of a realtime stack read with the official ``mcap`` Python
package (and its protobuf decoder): the whole scene is there and a viewer
can draw it."""

from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory

from conftest import (
    WORLD, reaches_map, rust_bin, stack_args, unique_namespace, wait_for_subscribers,
)

SIM_S = 6


def test_a_recording_holds_the_scene_with_stamped_log_times_in_zstd_chunks(procs, tmp_path):
    ns = unique_namespace("rec")
    out = tmp_path / "run.mcap"
    estimator, navigator, sim = stack_args(ns, mode="realtime")
    procs("estimator", estimator)
    procs("navigator", navigator)
    recorder = procs("record", [
        rust_bin("mfnav"), "record", "-o", out, "--namespace", ns,
        "--map", WORLD / "map.yaml", "--waypoints", WORLD / "waypoints.yaml",
        "--meta", "seed=1", "--meta", "descriptor=test_recording.py",
        "--idle-stop-s", "1.5", "--duration-s", "120",
    ])
    wait_for_subscribers(ns, "odom", 2)
    wait_for_subscribers(ns, "pose", 2)
    driver = procs("sim", sim + ["--time-limit-s", str(SIM_S)])
    assert driver.wait(120) == 5, "the sim driver should stop at its time limit (exit 5)"
    assert recorder.wait(60) == 0, "mfnav record should stop once the stack is idle"
    size = out.stat().st_size
    print(f"{size / SIM_S / 1e6:.2f} MB per simulated second")

    with open(out, "rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True, validate_crcs=True).records if isinstance(r, Chunk)]
    assert chunks and {c.compression for c in chunks} == {"zstd"}

    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        topics = {c.topic: c for c in summary.channels.values()}
        for t in ("/map", "/scan", "/tf", "/tf_static", "/pose", "/particles",
                  "/waypoints", "/path", "/ground_truth", "/raw/scan", "/raw/pose"):
            assert t in topics, f"no {t} channel: {sorted(topics)}"
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["mfnav"]["seed"] == "1"
        assert meta["mfnav"]["log_time"] == "stamp"
        assert "mfnav::LaserScan.v1" in meta["mfnav"]["wire_types"]
        attached = {a.name for a in reader.iter_attachments()}
        assert any(n.endswith("map.yaml") for n in attached), attached
        assert any(n.endswith("waypoints.yaml") for n in attached), attached

        parents = {}
        frames = set()
        maps = 0
        scans = 0
        for schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=[t for t in topics if not t.startswith("/raw/")
                        and topics[t].message_encoding == "protobuf"]):
            # Log time is the stamp: the message's own, as a viewer sees it.
            assert message.log_time == message.publish_time, channel.topic
            if hasattr(decoded, "timestamp") and decoded.HasField("timestamp"):
                ts = decoded.timestamp.seconds * 10**9 + decoded.timestamp.nanos
                assert ts == message.log_time or channel.topic in ("/map", "/tf_static"), (
                    f"{channel.topic}: stamp {ts} != log time {message.log_time}"
                )
            if channel.topic in ("/tf", "/tf_static"):
                for t in decoded.transforms:
                    parents[t.child_frame_id] = t.parent_frame_id
            elif channel.topic == "/waypoints":
                frames.update(e.frame_id for e in decoded.entities)
            elif hasattr(decoded, "frame_id"):
                frames.add(decoded.frame_id)
            maps += channel.topic == "/map"
            scans += channel.topic == "/scan"
        assert maps == 1
        assert scans >= 35 * (SIM_S - 1), f"{scans} scans in {SIM_S} s"
        frames |= {"base_link", "base_link_truth"}
        assert {"laser", "map"} <= frames
        for f in frames:
            assert reaches_map(f, parents), f"{f} does not reach map: {parents}"

        # The raw channels' log times are stamps too, in simulated time:
        # the span of the scans is the run's.
        raw = [m.log_time for _, _, m in reader.iter_messages(topics=["/raw/scan"])]
        span_s = (max(raw) - min(raw)) / 1e9
        assert SIM_S - 1.0 <= span_s <= SIM_S + 0.5, span_s
