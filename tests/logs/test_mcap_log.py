"""Crash-safe MCAP log: round trip, schemas, sequences, truncation, and a SIGKILL mid-run."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from mcap.reader import make_reader

from spibot.logs.mcap_log import McapLog, read_events, read_log

WRITER_SCRIPT = """
import sys, time
from spibot.logs.mcap_log import McapLog
log = McapLog(sys.argv[1], fsync_interval_s=0.2)
i = 0
while True:
    t = i * 0.02
    log.write("/robot/state", t, {"i": i, "x": 0.1 * i, "ok": True})
    log.write("/robot/imu", t, {"i": i, "acc": [0.0, 0.0, 9.81]})
    log.write("/link/frames", t, {"i": i, "hex": "fd1c00"})
    if i % 100 == 0:
        log.mark_event(t, "checkpoint", i=i)
    i += 1
    if i % 50 == 0:
        time.sleep(0.001)  # let the parent see progress
"""


def test_round_trip_schema_sequence_and_summary(tmp_path: Path):
    path = tmp_path / "mission.mcap"
    with McapLog(path) as log:
        for i in range(10):
            assert log.write("/a", i * 0.02, {"i": i, "v": float("nan") if i == 3 else 1.5}) == i
        log.write("/b", 0.5, {"name": "x", "nested": {"k": [1, 2]}})
        log.mark_event(0.3, "grasp_confirmed", attempt=1)
    got = list(read_log(path))
    a = [p for topic, _, p in got if topic == "/a"]
    assert [p["i"] for p in a] == list(range(10))
    assert a[3]["v"] is None  # NaN is not JSON: stored as null
    assert ("/events", 0.3, {"t": 0.3, "kind": "grasp_confirmed", "attempt": 1}) in got
    assert read_events(path) == [{"t": 0.3, "kind": "grasp_confirmed", "attempt": 1}]
    with open(path, "rb") as f:  # a finished file has a summary (indexed, seekable readers)
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary.statistics.message_count == 12
        schemas = {s.name: json.loads(s.data) for s in summary.schemas.values()}
        assert schemas["a"]["properties"]["i"] == {"type": "number"}
        assert all(c.message_encoding == "json" for c in summary.channels.values())
        seqs = [m.sequence for _, c, m in reader.iter_messages(topics=["/a"])]
        assert seqs == list(range(10))


def test_truncated_file_yields_complete_chunks(tmp_path: Path):
    path = tmp_path / "m.mcap"
    log = McapLog(path, chunk_size=4096, fsync_interval_s=1e9)
    for i in range(2000):
        log.write("/s", i * 0.02, {"i": i})
    log.sync()
    synced_size = path.stat().st_size
    for i in range(2000, 2100):
        log.write("/s", i * 0.02, {"i": i})
    log.close()
    data = path.read_bytes()
    for cut in (synced_size, synced_size + 50, len(data) - 3, len(data) // 2, 20):
        part = tmp_path / "cut.mcap"
        part.write_bytes(data[:cut])
        ids = [p["i"] for _, _, p in read_log(part)]
        assert ids == list(range(len(ids)))  # a clean prefix, nothing garbled
        if cut >= synced_size:
            assert len(ids) >= 2000


def test_log_readable_after_sigkill(tmp_path: Path):
    path = tmp_path / "killed.mcap"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen([sys.executable, "-c", WRITER_SCRIPT, str(path)], env=env)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if path.with_name("killed.events.jsonl").exists() and len(read_events(path)) >= 4:
                break
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    events = read_events(path)
    assert len(events) >= 4
    last_marked = events[-1]["i"]
    got = list(read_log(path))
    for topic in ("/robot/state", "/robot/imu", "/link/frames"):
        ids = [p["i"] for tp, _, p in got if tp == topic]
        assert ids == list(range(len(ids)))  # in order, no gaps
        assert len(ids) > last_marked  # everything up to the last fsync survived
    marked = [p["i"] for tp, _, p in got if tp == "/events"]
    assert marked[: len(events)] == [e["i"] for e in events]


def test_write_is_cheap_enough_to_count_syncs(tmp_path: Path):
    log = McapLog(tmp_path / "x.mcap", fsync_interval_s=3600)
    for i in range(500):
        log.write("/s", i * 0.02, {"i": i})
    assert log.syncs == 0  # no fsync per write
    log.mark_event(10.0, "abort", reason="unsafe")
    assert log.syncs == 1
    log.close()
