"""repair.py: a recorder killed with SIGKILL leaves a bag that repair_bag makes readable by all readers."""

from __future__ import annotations

import hashlib
import shutil
import signal
import subprocess
import textwrap
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from flutter_ros.bag.errors import BagReaderError, BagRepairError
from flutter_ros.bag.repair import find_unfinished_bags, repair_bag
from flutter_ros.bag.writer import BagWriter
from flutter_ros.cli import main as cli_main
from flutter_ros.runs.reader import read_fin_run
from tests.bag.bag_helpers import python, subprocess_env, write_sample_bag
from tests.bag.full_disk import fill, remount_read_only, small_tmpfs

BATCH = 100
KILLED_WRITER = textwrap.dedent(f"""
    import sys, time
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from flutter_ros.bag.writer import BagWriter

    writer = BagWriter(sys.argv[1], chunk_size=8 * 1024, parameters={{"speed": 13.0}})
    writer.add_topic("/fin/joint_states", "sensor_msgs/msg/JointState")
    i = 0
    while True:
        for _ in range({BATCH}):
            msg = JointState(name=["alpha", "beta"], position=[float(i), 0.0], velocity=[0.0, 0.0],
                             effort=[0.0, 0.0])
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 1_000_000, 1_000_000_000)
            writer.write("/fin/joint_states", serialize_message(msg), 1_000_000_000 + i * 1_000_000)
            i += 1
        print(i, flush=True)  # at most i + {BATCH} were written when the kill lands
        time.sleep(0.002)
""")


@pytest.fixture
def killed_bag(tmp_path: Path) -> tuple[Path, int]:
    """A bag whose recorder got SIGKILL mid-run, and the upper bound of messages it had written."""
    bag = tmp_path / "bags" / "killed"
    process = subprocess.Popen([python(), "-c", KILLED_WRITER, str(bag)], stdout=subprocess.PIPE, text=True,
                               env=subprocess_env())
    last = 0
    try:
        deadline = time.monotonic() + 30
        while last < 5000 and time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line:
                break
            last = int(line)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
        last = max([last, *(int(line) for line in process.stdout.read().split())])
    finally:
        if process.poll() is None:
            process.kill()
    assert last >= 5000, "the writer subprocess did not get going"
    return bag, last + BATCH


@pytest.mark.slow
def test_killed_bag_is_detected_refused_and_repaired(killed_bag):
    bag, written_at_most = killed_bag
    assert not (bag / "metadata.yaml").exists()
    assert find_unfinished_bags(bag.parent) == [bag]
    with pytest.raises(BagReaderError, match="flutter-ros bag repair"):
        read_fin_run(bag)

    report = repair_bag(bag)
    assert 0 < report.messages <= written_at_most
    assert report.per_topic == {"/fin/joint_states": report.messages}
    assert report.originals == (bag / "killed_0.mcap.orig",) and report.originals[0].is_file()
    assert find_unfinished_bags(bag.parent) == []

    # our reader: the complete chunks are an unbroken prefix of what was written
    run = read_fin_run(bag)
    assert list(run.alpha) == [float(i) for i in range(report.messages)]
    assert run.metadata["parameters"] == {"speed": 13.0}

    # rosbags
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert [c.msgcount for c in reader.connections] == [report.messages]
        rosbags_values = [reader.deserialize(raw, c.msgtype).position[0] for c, _t, raw in reader.messages()]
    assert rosbags_values == list(run.alpha)

    # mcap + mcap_ros2
    with open(bag / "killed_0.mcap", "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_summary().statistics.message_count == report.messages
        mcap_values = [d.decoded_message.position[0] for d in reader.iter_decoded_messages()]
    assert mcap_values == list(run.alpha)

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["message_count"] == report.messages
    assert "flutter_ros/parameters" in info["custom_data"]

    # the repaired file's own rosbag2 record describes what the file holds, not the stale open-time record
    with open(bag / "killed_0.mcap", "rb") as stream:
        records = [m for m in make_reader(stream).iter_metadata() if m.name == "rosbag2"]
    assert len(records) == 1
    held = yaml.safe_load(records[0].metadata["serialized_metadata"])  # rosbag2: no wrapper key
    assert held["message_count"] == report.messages
    assert held["topics_with_message_count"][0]["message_count"] == report.messages
    assert "flutter_ros/parameters" in held["custom_data"]

    again = repair_bag(bag)
    assert not again.rewritten and again.messages == report.messages


@pytest.mark.slow
def test_cli_repair_and_info(killed_bag, capsys):
    bag, _ = killed_bag
    assert cli_main(["bag", "repair", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "Recovered" in out and "/fin/joint_states" in out and ".orig" in out
    assert cli_main(["bag", "info", str(bag)]) == 0
    assert "sensor_msgs/msg/JointState" in capsys.readouterr().out
    assert cli_main(["bag", "info", str(bag.parent / "missing")]) == 1


def test_live_bag_is_left_alone(tmp_path):
    writer = BagWriter(tmp_path / "live")
    try:
        writer.add_topic("/fin/speed_cmd", "std_msgs/msg/Float64")
        assert find_unfinished_bags(tmp_path) == []
        with pytest.raises(BagRepairError, match="still being recorded"):
            repair_bag(tmp_path / "live")
    finally:
        writer.close()
    assert find_unfinished_bags(tmp_path) == []


def test_complete_bag_missing_its_metadata_yaml(tmp_path):
    bag = tmp_path / "no_yaml"
    written = write_sample_bag(bag, n=20)
    (bag / "metadata.yaml").unlink()
    assert find_unfinished_bags(tmp_path) == [bag]
    report = repair_bag(bag)
    assert report.messages == len(written) and not report.rewritten
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert sum(c.msgcount for c in reader.connections) == len(written)


def test_nothing_to_repair(tmp_path):
    with pytest.raises(BagRepairError, match="no bag"):
        repair_bag(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagRepairError, match="no .mcap"):
        repair_bag(tmp_path / "empty")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "junk_0.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagRepairError):
        repair_bag(tmp_path / "junk")
    assert find_unfinished_bags(tmp_path / "missing") == []


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.slow
@pytest.mark.parametrize("disk", ["full", "read-only"])
def test_repair_on_a_full_or_read_only_disk_says_so_and_leaves_the_original(killed_bag, tmp_path, capsys, disk):
    source, _ = killed_bag
    with small_tmpfs(tmp_path / "disk", size="4m") as mount:
        bag = mount / "killed"
        shutil.copytree(source, bag)
        original = bag / "killed_0.mcap"
        before = (_digest(original), sorted(p.name for p in bag.iterdir()))
        if disk == "full":
            fill(mount)
        else:
            remount_read_only(mount)
        assert cli_main(["bag", "repair", str(bag)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1
        assert ("No space left on device" if disk == "full" else "Read-only file system") in err
        assert "the original is untouched" in err
        assert (_digest(original), sorted(p.name for p in bag.iterdir())) == before
