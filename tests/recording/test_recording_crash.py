"""Durability: a writer that dies keeps every ended trial; the repair copies them exactly."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from mcap.exceptions import McapError
from mcap.records import Message
from mcap.stream_reader import StreamReader

from study.errors import RecordingError
from study.recording import (
    EVENTS_TOPIC,
    SessionWriter,
    copy_messages,
    inspect_recording,
    is_complete,
    read_topics,
)
from study.recording.reader import _Scan
from tests.helpers import FORCE, METADATA, SAMPLES, STATE, Sessions

REPO = Path(__file__).resolve().parents[2]


def _messages(path: Path) -> list[tuple[str, int, int, int, bytes]]:
    """(topic, log time, publish time, sequence, data) of every message, in file order."""
    scan = _Scan(path, allow_incomplete=True)
    out = []
    for batch in scan.batches():
        for cid, seq, log, pub, data in zip(batch.channel_ids, batch.sequences,
                                            batch.log_times, batch.publish_times, batch.data):
            out.append((scan.topic_of(cid), log, pub, seq, data))
    return out


def _assert_holds_trials(frames: dict[str, pd.DataFrame], trials: list[int]) -> None:
    assert sorted(set(frames[STATE].trial)) == trials
    assert len(frames[STATE]) == len(frames[FORCE]) == SAMPLES * len(trials)
    assert list(frames[EVENTS_TOPIC].event) == ["trial_start", "trial_end"] * len(trials)


def _snapshot(writer: SessionWriter, name: str) -> Path:
    """The file as a crash would leave it now (what has reached the OS)."""
    copy = writer.path.with_name(name)
    copy.write_bytes(writer.path.read_bytes())
    return copy


def test_copy_before_close_recovers_ended_trials(sessions):
    writer = sessions.open("a.mcap")
    for trial in range(3):
        sessions.write_trial(writer, trial)
    sessions.write_trial(writer, 3, end=False)  # in progress: must not be recovered
    crashed = _snapshot(writer, "crashed.mcap")
    writer.close()

    assert not is_complete(crashed)
    with pytest.raises(RecordingError, match="crashed.mcap: recording is unfinished"):
        read_topics(crashed)
    frames = read_topics(crashed, allow_incomplete=True)
    _assert_holds_trials(frames, [0, 1, 2])
    full = read_topics(sessions.write("full.mcap", trials=range(3)))
    for topic in full:
        pd.testing.assert_frame_equal(frames[topic], full[topic], check_exact=True)
    # mcap's own stream reader gets the same messages before it hits the missing footer
    seen = 0
    with open(crashed, "rb") as f, pytest.raises(McapError):
        for record in StreamReader(f, validate_crcs=True).records:
            seen += isinstance(record, Message)
    assert seen == sum(len(frame) for frame in frames.values())


def test_sigkill_after_second_trial(sessions, tmp_path):
    path = tmp_path / "killed.mcap"
    child = subprocess.Popen([sys.executable, "-m", "tests.helpers", "crash", str(path)],
                             cwd=REPO, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().startswith("ended 2"), "the writer did not get there"
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.kill()
        child.wait(timeout=30)
        child.stdout.close()
    assert child.returncode == -signal.SIGKILL
    assert not is_complete(path)
    frames = read_topics(path, allow_incomplete=True)
    _assert_holds_trials(frames, [0, 1])
    info = inspect_recording(path)
    assert not info.complete and info.problem and info.message_count == 2 * (2 + 2 * SAMPLES)


def test_every_truncation_reads_a_prefix_of_whole_chunks(sessions):
    """However the file is cut, reading gives the messages of some first chunks, no error."""
    path = sessions.write("a.mcap", chunk_size=2048, trials=range(2))
    data = path.read_bytes()
    everything = _messages(path)
    cut = path.with_name("cut.mcap")
    counts = set()
    for size in list(range(0, 120)) + list(range(120, len(data), 389)) + [len(data) - 1]:
        cut.write_bytes(data[:size])
        if size < 8:
            with pytest.raises(RecordingError, match="not an MCAP recording"):
                read_topics(cut, allow_incomplete=True)
            continue
        got = _messages(cut)
        assert got == everything[:len(got)], size
        counts.add(len(got))
        assert not is_complete(cut)
        assert inspect_recording(cut).message_count == len(got)
    assert len(counts) > 10 and max(counts) == len(everything)  # cuts in the summary lose none


def test_context_manager_aborts_on_error(sessions):
    with pytest.raises(RuntimeError):
        with sessions.open("a.mcap") as writer:
            sessions.write_trial(writer, 0)
            sessions.write_trial(writer, 1, end=False)
            raise RuntimeError("simulation failed")
    assert writer.closed and not is_complete(writer.path)
    _assert_holds_trials(read_topics(writer.path, allow_incomplete=True), [0])


def _interrupted(sessions: Sessions) -> Path:
    """A session that ended trials 0 and 1 and died during trial 2."""
    writer = sessions.open("interrupted.mcap")
    sessions.write_trial(writer, 0)
    sessions.write_trial(writer, 1)
    sessions.write_trial(writer, 2, end=False)
    writer.abort()
    return writer.path


def test_repair_then_continue_equals_uninterrupted(sessions):
    full = sessions.write("full.mcap", trials=range(4))
    broken = _interrupted(sessions)

    with sessions.open("repaired.mcap") as writer:
        copied = copy_messages(broken, writer, before_ns=Sessions.start_ns(2))
        for trial in (2, 3):
            sessions.write_trial(writer, trial)
    assert copied == 2 * (2 + 2 * SAMPLES)
    assert is_complete(writer.path)
    assert _messages(writer.path) == _messages(full)
    repaired, reference = read_topics(writer.path), read_topics(full)
    assert list(repaired) == list(reference)
    for topic in reference:
        pd.testing.assert_frame_equal(repaired[topic], reference[topic], check_exact=True)
    assert inspect_recording(writer.path).metadata == inspect_recording(full).metadata


def test_repair_of_a_finished_file_cuts_at_the_time(sessions):
    full = sessions.write("full.mcap", trials=range(3))
    with sessions.open("copy.mcap") as writer:
        assert copy_messages(full, writer, before_ns=Sessions.start_ns(1)) == 2 + 2 * SAMPLES
    _assert_holds_trials(read_topics(writer.path), [0])


def test_repair_needs_the_same_topics_and_schemas(sessions, tmp_path):
    broken = _interrupted(sessions)
    bare = SessionWriter(tmp_path / "bare.mcap", metadata=METADATA)
    with pytest.raises(RecordingError, match="topic /device/state is not registered"):
        copy_messages(broken, bare, before_ns=Sessions.start_ns(2))
    bare.close()
    other = SessionWriter(tmp_path / "other.mcap", metadata=METADATA)
    other.add_state_topic(STATE, [("x_m", "Handle position, m")], title="study.DeviceState")
    other.add_state_topic(FORCE, [("fz_n", "Vertical force, N")])
    with pytest.raises(RecordingError, match="topic /device/state has another schema"):
        copy_messages(broken, other, before_ns=Sessions.start_ns(2))
    other.close()
    writer = sessions.open("interrupted.mcap.new")
    with pytest.raises(RecordingError, match="onto itself"):
        copy_messages(writer.path, writer, before_ns=1)
    writer.close()
