"""reader.py: the fin's series, summaries, decoding fallbacks, rosbag2's own bags, truncated files."""

from __future__ import annotations

import shutil
import warnings

import numpy as np
import pytest

from flutter_ros.bag import decoding
from flutter_ros.bag.errors import BagReaderError
from flutter_ros.bag.reader import BagReader, bag_info, iter_messages
from flutter_ros.interface.settings import TopicNames
from flutter_ros.interface.topics import HINGE_MOMENT
from flutter_ros.runs.reader import read_fin_run


def test_fin_run_holds_what_was_recorded(sample_bag):
    bag, written = sample_bag
    run = read_fin_run(bag)
    joints = [m for t, _ty, m, _l in written if t == "/fin/joint_states"]
    n = len(joints)
    np.testing.assert_array_equal(run.t, np.arange(n) * 1_000_000 / 1e9)
    np.testing.assert_array_equal(run.alpha, [m.position[0] for m in joints])
    np.testing.assert_array_equal(run.beta_rate, [m.velocity[1] for m in joints])
    np.testing.assert_array_equal(run.hinge_moment, 0.1 * np.arange(n) - 2.0)  # /fin/hinge_moment torque.y
    np.testing.assert_array_equal(run.signal("hinge_moment")[0], run.t)
    # the flight condition every 10th state: speed 300 + k m/s and offset 0.001 k rad from state k on
    speed = run.conditions["airspeed_mps"]
    np.testing.assert_array_equal(speed.times, run.t[::10])
    np.testing.assert_array_equal(speed.values, 300.0 + np.arange(0, n, 10))
    np.testing.assert_array_equal(run.airspeed_mps, 300.0 + 10 * (np.arange(n) // 10))
    np.testing.assert_array_equal(run.conditions["offset"].values, 0.001 * np.arange(0, n, 10))
    assert run.conditions.at(run.t[25])["airspeed_mps"] == 320.0
    np.testing.assert_array_equal(run.signal("speed_cmd")[1], 250.0 + np.arange(0, n, 25))
    np.testing.assert_array_equal(run.signal("offset_cmd")[1], 0.002 * np.arange(0, n, 25))
    assert np.all(np.diff(run.signal("offset_cmd")[0]) > 0)
    assert run.metadata["parameters"] == {"speed": 13.0, "freeplay_half_width": 0.001745, "name": "t"}
    assert run.conditions["freeplay_half_width"].initial == 0.001745  # recorded parameters: held from the start
    assert {t.name for t in run.metadata["topics"]} >= {"/fin/joint_states", "/diagnostics"}


def test_hinge_moment_falls_back_to_the_beta_effort(tmp_path):
    from tests.bag.bag_helpers import write_sample_bag

    bag = tmp_path / "no_wrench"
    written = write_sample_bag(bag, n=30)
    run = read_fin_run(bag, names=TopicNames.of({HINGE_MOMENT: "/not/recorded"}))
    np.testing.assert_array_equal(run.hinge_moment, [m.effort[1] for t, _ty, m, _l in written
                                                         if t == "/fin/joint_states"])


def test_dynamic_decoding_from_the_embedded_schema(sample_bag, monkeypatch):
    """Without rclpy types, mcap_ros2 decodes from the schema text the writer embedded."""
    bag, written = sample_bag
    monkeypatch.setattr(decoding.Decoder, "_rclpy", staticmethod(lambda *args: None))
    run = read_fin_run(bag)
    np.testing.assert_array_equal(run.alpha, [m.position[0] for t, _ty, m, _l in written
                                                 if t == "/fin/joint_states"])
    diagnostics = [m.msg for m in iter_messages(bag, ["/diagnostics"])]
    assert type(diagnostics[0]).__module__ != "diagnostic_msgs.msg._diagnostic_array"
    assert diagnostics[1].status[0].values[0].value == "50"


def test_bag_info_and_bare_mcap(sample_bag):
    bag, written = sample_bag
    info = bag_info(bag)
    bare = bag_info(bag / "sample_0.mcap")
    assert info.message_count == bare.message_count == len(written)
    assert info.start_ns == written[0][3] and info.end_ns == max(log for *_, log in written)
    assert {t.name: t.message_count for t in info.topics}["/fin/speed_cmd"] == 8
    assert "sensor_msgs/msg/JointState" in info.format()
    assert info.custom_data and not bare.custom_data
    assert read_fin_run(bag / "sample_0.mcap").metadata["parameters"]["speed"] == 13.0


@pytest.mark.parametrize("name", ["only_topics.mcap", "talker", "bag_with_topics_and_service_events"])
def test_rosbag2_bags_without_fin_topics_fail_clearly(fixtures_dir, name):
    with pytest.raises(BagReaderError, match="none of the fin's topics") as error:
        read_fin_run(fixtures_dir / name)
    for topic in bag_info(fixtures_dir / name).topics:
        assert topic.name in str(error.value)


def test_rosbag2_talker_bag_decodes(fixtures_dir):
    info = bag_info(fixtures_dir / "talker")
    assert info.message_count == 20
    data = [m.msg.data for m in iter_messages(fixtures_dir / "talker", ["/topic"])]
    assert data[0] == "Hello, world! 0" and len(data) == 10


def test_rosbag2_bare_mcap_decodes(fixtures_dir):
    events = list(iter_messages(fixtures_dir / "only_topics.mcap"))
    assert len(events) == 7 and events[0].msg.node == "/introspection_client"


def test_service_event_channels_are_skipped_with_a_warning(fixtures_dir):
    bag = fixtures_dir / "bag_with_topics_and_service_events"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        messages = list(iter_messages(bag))
    skipped = [str(w.message) for w in caught if "cannot decode" in str(w.message)]
    assert {m.topic for m in messages} == {"/test_topic1", "/test_topic2"}
    assert len(skipped) == 2 and all("_service_event" in text and "'---'" in text for text in skipped)
    assert messages[0].msg.string_value_default1 == "Hello world!"


def test_truncated_file_suggests_repair(sample_bag, tmp_path):
    bag, _ = sample_bag
    broken = tmp_path / "broken"
    shutil.copytree(bag, broken)
    mcap = broken / "sample_0.mcap"
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    with pytest.raises(BagReaderError, match="flutter-ros bag repair"):
        read_fin_run(broken)
    with pytest.raises(BagReaderError, match="unfinished"):
        BagReader(mcap)


def test_missing_bag(tmp_path):
    with pytest.raises(BagReaderError, match="no bag"):
        bag_info(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagReaderError, match="no .mcap"):
        bag_info(tmp_path / "empty")


def _chunked_mcap(path, log_times, chunk_size):
    """An MCAP file of two channels whose messages carry their index, written in the given log-time order
    into chunks of about ``chunk_size`` bytes."""
    from mcap.writer import Writer

    with open(path, "wb") as stream:
        writer = Writer(stream, chunk_size=chunk_size)
        writer.start()
        schema = writer.register_schema("std_msgs/msg/Empty", "ros2msg", b"")
        channels = [writer.register_channel(topic, "cdr", schema) for topic in ("/a", "/b")]
        for k, t in enumerate(log_times):
            writer.add_message(channels[k % 2], log_time=int(t), publish_time=int(t), data=k.to_bytes(4, "little"))
        writer.finish()


@pytest.mark.parametrize("case", ["in order", "ties", "shuffled within chunks", "overlapping chunks"])
def test_chunked_reading_keeps_mcaps_log_time_order(tmp_path, case):
    """The chunk-by-chunk read yields what mcap's heap yields (log time, then file position), message for
    message, for every topic selection: chunks written in time order (with ties and with messages out of
    order inside a chunk) and chunks whose time ranges overlap (mcap's own path)."""
    from mcap.reader import SeekingReader

    from flutter_ros.bag.reader import in_log_time_order

    rng = np.random.default_rng(7)
    times = np.arange(2000) * 10
    if case == "ties":
        times = times // 40 * 40
    elif case == "shuffled within chunks":
        # the chunks of the in-order file (records of one size: the same chunks whatever the times)
        _chunked_mcap(tmp_path / "in_order.mcap", times, chunk_size=2048)
        with open(tmp_path / "in_order.mcap", "rb") as stream:
            ends = sorted(c.message_end_time for c in SeekingReader(stream).get_summary().chunk_indexes)
        blocks = np.split(times, np.searchsorted(times, ends[:-1], side="right"))
        times = np.concatenate([rng.permutation(block) for block in blocks])
    elif case == "overlapping chunks":
        times = times + rng.integers(0, 5000, times.size)
    path = tmp_path / "run.mcap"
    _chunked_mcap(path, times, chunk_size=2048)
    with open(path, "rb") as stream:
        reader = SeekingReader(stream)
        chunks = sorted(reader.get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
        assert len(chunks) > 10
        overlap = any(a.message_end_time > b.message_start_time for a, b in zip(chunks, chunks[1:]))
        assert overlap == (case == "overlapping chunks")
        for topics in (None, ["/a"], ["/b"], ["/a", "/b"], ["/missing"], "/a", []):
            expected = [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(topics=topics,
                                                                                         log_time_order=True)]
            got = [(c.topic, m.log_time, m.data) for _, c, m in in_log_time_order(reader, topics)]
            assert got == expected
            wanted = {"/a", "/b"} if topics is None else {topics} if isinstance(topics, str) else set(topics)
            assert len(got) == 1000 * len(wanted & {"/a", "/b"})


def test_chunked_reading_of_rosbag2s_own_files(fixtures_dir):
    """On the bags rosbag2 wrote: the same messages in the same order as mcap's heap."""
    from mcap.reader import SeekingReader

    from flutter_ros.bag.reader import in_log_time_order

    files = sorted(fixtures_dir.rglob("*.mcap"))
    assert files
    for file in files:
        with open(file, "rb") as stream:
            reader = SeekingReader(stream)
            expected = [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(log_time_order=True)]
            assert expected
            assert [(c.topic, m.log_time, m.data) for _, c, m in in_log_time_order(reader)] == expected
