"""writer.py: a bag that our reader, rosbags, mcap + mcap_ros2 and the npm/Foxglove stack all read back
message for message, laid out as rosbag2 Jazzy lays it out."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import textwrap
import time

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.typesys import Stores, get_typestore

from flutter_ros.bag.errors import BagWriterError
from flutter_ros.bag.reader import iter_messages
from flutter_ros.bag.writer import BagWriter
from tests.bag.bag_helpers import joint_state, python, subprocess_env, write_sample_bag

METADATA_KEYS = [
    "version", "storage_identifier", "duration", "starting_time", "message_count", "topics_with_message_count",
    "compression_format", "compression_mode", "relative_file_paths", "files", "custom_data", "ros_distro",
]


def _counts(messages) -> dict[str, int]:
    counts: dict[str, int] = {}
    for topic, *_ in messages:
        counts[topic] = counts.get(topic, 0) + 1
    return counts


def _by_topic(messages) -> dict[str, list]:
    out: dict[str, list] = {}
    for topic, _type, msg, _log in messages:
        out.setdefault(topic, []).append(msg)
    return out


def test_round_trip_through_our_reader(sample_bag):
    bag, written = sample_bag
    read = list(iter_messages(bag))
    assert [(m.topic, m.type, m.log_time) for m in read] == [(t, ty, log) for t, ty, _m, log in written]
    for got, (_topic, _type, msg, _log) in zip(read, written):
        assert got.msg == msg
    joint = [m for m in read if m.topic == "/fin/joint_states"]
    assert joint[5].publish_time == 5_000_000  # the header stamp


def test_layout_and_metadata_yaml(sample_bag):
    bag, written = sample_bag
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "sample_0.mcap"]
    document = yaml.safe_load((bag / "metadata.yaml").read_text())
    info = document["rosbag2_bagfile_information"]
    assert list(document) == ["rosbag2_bagfile_information"]
    assert list(info) == METADATA_KEYS
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["ros_distro"] == "jazzy"
    assert info["relative_file_paths"] == ["sample_0.mcap"]
    logs = [log for *_, log in written]
    assert info["starting_time"]["nanoseconds_since_epoch"] == min(logs)
    assert info["duration"]["nanoseconds"] == max(logs) - min(logs)
    assert info["message_count"] == len(written) == info["files"][0]["message_count"]
    counts = _counts(written)
    for entry in info["topics_with_message_count"]:
        topic = entry["topic_metadata"]
        assert list(topic) == ["name", "type", "serialization_format", "offered_qos_profiles",
                               "type_description_hash"]
        assert entry["message_count"] == counts[topic["name"]]
        assert topic["serialization_format"] == "cdr"
        assert isinstance(topic["offered_qos_profiles"], list) and topic["offered_qos_profiles"][0]["history"]
        assert topic["type_description_hash"].startswith("RIHS01_")
    custom = info["custom_data"]
    assert json.loads(custom["flutter_ros/parameters"])["speed"] == 13.0
    assert json.loads(custom["flutter_ros/dropped"]) == dict.fromkeys(counts, 0)


def test_mcap_records_match_rosbag2(sample_bag):
    bag, written = sample_bag
    with open(bag / "sample_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        header, summary = reader.get_header(), reader.get_summary()
        records = list(reader.iter_metadata())
    yaml_topics = {
        e["topic_metadata"]["name"]: e["topic_metadata"]
        for e in yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"][
            "topics_with_message_count"]
    }
    assert header.profile == "ros2" and header.library.startswith("flutter_ros")
    assert summary.statistics.message_count == len(written) and summary.chunk_indexes
    assert all(s.encoding == "ros2msg" and s.name.count("/") == 2 for s in summary.schemas.values())
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        topic = yaml_topics[channel.topic]
        assert yaml.safe_load(channel.metadata["offered_qos_profiles"]) == topic["offered_qos_profiles"]
        assert channel.metadata["topic_type_hash"] == topic["type_description_hash"]
    names = [r.name for r in records]
    assert names == ["rosbag2", "flutter_ros/parameters", "rosbag2"]
    opening, closing = (yaml.safe_load(r.metadata["serialized_metadata"]) for r in records if r.name == "rosbag2")
    assert opening["message_count"] == 0 and opening["starting_time"]["nanoseconds_since_epoch"] == 2**63 - 1
    assert closing["message_count"] == len(written) and "rosbag2_bagfile_information" not in closing
    assert json.loads(records[1].metadata["speed"]) == 13.0


def test_mcap_ros2_decoder_reads_every_message(sample_bag):
    bag, written = sample_bag
    with open(bag / "sample_0.mcap", "rb") as stream:
        decoded = list(make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    assert [d.channel.topic for d in decoded] == [t for t, *_ in written]
    for item, (_topic, _type, msg, _log) in zip(decoded, written):
        if item.channel.topic == "/fin/joint_states":
            assert list(item.decoded_message.position) == list(msg.position)
            assert item.decoded_message.name == ["alpha", "beta"]
        elif item.channel.topic == "/fin/hinge_moment":
            assert item.decoded_message.wrench.torque.y == msg.wrench.torque.y


def test_rosbags_reads_counts_and_values_and_verifies_the_hash(sample_bag):
    bag, written = sample_bag
    counts = _counts(written)
    expected = _by_topic(written)
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == counts
        got: dict[str, list] = {}
        for connection, _timestamp, raw in reader.messages():
            got.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    assert {topic: len(v) for topic, v in got.items()} == counts
    for ours, theirs in zip(expected["/fin/joint_states"], got["/fin/joint_states"]):
        assert list(theirs.position) == list(ours.position) and list(theirs.effort) == list(ours.effort)
    assert [m.data for m in got["/fin/speed_cmd"]] == [m.data for m in expected["/fin/speed_cmd"]]
    assert got["/diagnostics"][1].status[0].values[0].value == "50"

    # rosbags recomputes RIHS01 from the embedded text: a wrong hash in metadata.yaml is refused
    tampered = bag.parent / "tampered"
    shutil.copytree(bag, tampered)
    text = (tampered / "metadata.yaml").read_text()
    good = yaml.safe_load(text)["rosbag2_bagfile_information"]["topics_with_message_count"][0]
    digest = good["topic_metadata"]["type_description_hash"]
    (tampered / "metadata.yaml").write_text(text.replace(digest, "RIHS01_" + "0" * 64, 1))
    with pytest.raises(AnyReaderError, match="hash mismatch"):
        with AnyReader([tampered], default_typestore=get_typestore(Stores.ROS2_JAZZY)):
            pass


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_npm_foxglove_stack_reads_counts_and_values(tmp_path, js_checker, compression):
    bag = tmp_path / f"js_{compression}"
    written = write_sample_bag(bag, n=120, compression=compression)
    result = js_checker(bag / f"{bag.name}_0.mcap")
    assert result["profile"] == "ros2"
    assert [c["error"] for c in result["channels"]] == [None] * len(result["channels"])
    assert int(result["statistics"]["messageCount"]) == len(written)
    assert [(m["topic"], int(m["logTime"])) for m in result["messages"]] == [(t, log) for t, _ty, _m, log in written]
    for got, (topic, _type, msg, _log) in zip(result["messages"], written):
        if topic == "/fin/joint_states":
            assert got["msg"]["position"] == list(msg.position)
            assert got["msg"]["header"]["stamp"] == {"sec": msg.header.stamp.sec, "nanosec": msg.header.stamp.nanosec}
        elif topic == "/fin_controller/commands":
            assert got["msg"]["data"] == list(msg.data)
    assert result["metadataNames"].count("rosbag2") == 2


def test_log_time_never_goes_backwards(tmp_path):
    bag = tmp_path / "clamp"
    logs = [1_000, 3_000, 2_000, 5_000, 4_000]
    with BagWriter(bag, compression="none") as writer:
        writer.add_topic("/fin/joint_states", "sensor_msgs/msg/JointState")
        for i, log in enumerate(logs):
            writer.write("/fin/joint_states", serialize_message(joint_state(i)), log, 10 + i)
    with open(bag / "clamp_0.mcap", "rb") as stream:
        stored = [(m.log_time, m.publish_time) for _s, _c, m in make_reader(stream).iter_messages(log_time_order=False)]
    assert stored == [(1_000, 10), (3_000, 11), (3_000, 12), (5_000, 13), (5_000, 14)]


def test_overflow_drops_and_counts_without_blocking(tmp_path):
    bag = tmp_path / "overflow"
    data = serialize_message(joint_state(1))
    with BagWriter(bag, queue_size=1) as writer:
        writer.add_topic("/fin/joint_states", "sensor_msgs/msg/JointState")
        writer.add_topic("/fin/other", "sensor_msgs/msg/JointState")
        start = time.perf_counter()
        accepted = sum(writer.write("/fin/joint_states", data, 1_000 + i) for i in range(2000))
        elapsed = time.perf_counter() - start
        dropped = writer.dropped
    assert dropped["/fin/joint_states"] > 0 and dropped["/fin/other"] == 0
    assert accepted + dropped["/fin/joint_states"] == 2000
    assert elapsed < 0.5  # never waits for the writer thread
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == accepted
    assert json.loads(info["custom_data"]["flutter_ros/dropped"]) == dropped


def test_refuses_an_existing_bag_directory(tmp_path):
    (tmp_path / "exists").mkdir()
    with pytest.raises(BagWriterError, match="already exists"):
        BagWriter(tmp_path / "exists")


def test_refuses_a_parent_that_is_not_a_folder(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(BagWriterError, match="cannot create"):
        BagWriter(tmp_path / "file" / "bag")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_refuses_an_unwritable_parent(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    with pytest.raises(BagWriterError, match="not writable"):
        BagWriter(locked / "bag")


def test_usage_errors_and_idempotent_close(tmp_path):
    writer = BagWriter(tmp_path / "usage")
    writer.add_topic("/a", "std_msgs/msg/Float64")
    with pytest.raises(BagWriterError, match="already added"):
        writer.add_topic("/a", "std_msgs/msg/Float64")
    with pytest.raises(BagWriterError, match="absolute"):
        writer.add_topic("b", "std_msgs/msg/Float64")
    with pytest.raises(BagWriterError, match="no_such_pkg"):
        writer.add_topic("/c", "no_such_pkg/msg/X")
    with pytest.raises(BagWriterError, match="not added"):
        writer.write("/nope", b"", 1)
    with pytest.raises(BagWriterError, match="compression"):
        BagWriter(tmp_path / "bad", compression="gzip")  # type: ignore[arg-type]
    writer.close()
    writer.close()
    with pytest.raises(BagWriterError, match="closed"):
        writer.write("/a", b"\x00\x01\x00\x00" + bytes(8), 2)
    assert (tmp_path / "usage" / "metadata.yaml").is_file()


SIGNAL_WRITER = textwrap.dedent("""
    import signal, sys, time
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64
    from flutter_ros.bag.writer import BagWriter

    writer = BagWriter(sys.argv[1], chunk_size=4096)
    writer.add_topic("/fin/speed_cmd", "std_msgs/msg/Float64")

    def stop(signum, frame):
        writer.close()
        sys.exit(0)

    signal.signal(signal.SIGTERM, stop)
    i = 0
    while True:
        writer.write("/fin/speed_cmd", serialize_message(Float64(data=float(i))), 1_000_000 + i)
        i += 1
        if i == 500:
            print("ready", flush=True)
        if i % 50 == 0:
            time.sleep(0.001)
""")


def test_close_from_a_signal_handler_finishes_the_bag(tmp_path):
    """The node's path: SIGTERM while the main thread is inside write() -> close() -> complete bag."""
    bag = tmp_path / "signalled"
    process = subprocess.Popen([python(), "-c", SIGNAL_WRITER, str(bag)], stdout=subprocess.PIPE, text=True,
                               env=subprocess_env())
    try:
        assert process.stdout.readline().strip() == "ready"
        time.sleep(0.2)
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=20) == 0
    finally:
        if process.poll() is None:
            process.kill()
    values = [m.msg.data for m in iter_messages(bag)]
    assert len(values) >= 500 and values == [float(i) for i in range(len(values))]
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == len(values)


def test_split_bag_holds_every_message_in_order_in_several_files(tmp_path):
    bag = tmp_path / "split"
    written = write_sample_bag(bag, n=400, split_interval=0.1, flush_interval=None)
    files = sorted(p.name for p in bag.glob("*.mcap"))
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(files) >= 3 and info["relative_file_paths"] == [f"split_{k}.mcap" for k in range(len(files))]
    assert sum(f["message_count"] for f in info["files"]) == info["message_count"] == len(written)
    for record in info["files"]:  # each file spans at most split_interval of log time
        assert record["duration"]["nanoseconds"] <= 100_000_000
    read = list(iter_messages(bag))
    assert [(m.topic, m.log_time) for m in read] == [(t, log) for t, _ty, _m, log in written]
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert sum(c.msgcount for c in reader.connections) == len(written)
        assert [t for _c, t, _raw in reader.messages()] == sorted(log for *_x, log in written)


def test_full_disk_at_open_is_a_writer_error_and_leaves_nothing(tmp_path):
    from tests.bag.full_disk import fill, small_tmpfs

    with small_tmpfs(tmp_path / "disk", size="64k") as disk:
        fill(disk)
        with pytest.raises(BagWriterError, match="No space left on device"):
            BagWriter(disk / "run")
        assert not (disk / "run").exists()
