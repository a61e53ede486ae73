"""inspect_recording figures, its terminal table, and the errors of unreadable files."""

from __future__ import annotations

import json
import struct

import pytest
from rich.console import Console

from study.errors import RecordingError, StudyError
from study.recording import (
    EVENTS_TOPIC,
    SessionWriter,
    inspect_recording,
    is_complete,
    read_attachment,
    read_topics,
    read_trial,
    recording_table,
)
from tests.helpers import FORCE, METADATA, SAMPLES, STATE, Sessions


def test_inspect_finished_file(sessions):
    path = sessions.write("a.mcap")
    info = inspect_recording(path)
    assert info.complete and info.problem is None
    assert info.path == str(path) and info.size_bytes == path.stat().st_size
    assert [t.topic for t in info.topics] == [EVENTS_TOPIC, STATE, FORCE]
    events, state = info.topic(EVENTS_TOPIC), info.topic(STATE)
    assert (events.message_encoding, events.schema_name, events.schema_encoding) == (
        "json", "study.TrialEvent", "jsonschema")
    assert (state.message_encoding, state.schema_name, state.schema_encoding) == (
        "protobuf", "study.DeviceState", "protobuf")
    assert events.message_count == 6 and state.message_count == 3 * SAMPLES
    assert (state.start_ns, state.end_ns) == (0, Sessions.end_ns(2))
    assert info.message_count == 6 + 6 * SAMPLES
    assert (info.start_ns, info.end_ns) == (0, Sessions.end_ns(2))
    assert info.duration_s == pytest.approx(Sessions.end_ns(2) / 1e9)
    assert info.chunk_count == 3
    assert info.metadata == {"session": METADATA}
    assert info.attachments == ("protocol.yaml",)
    assert info.library.startswith("haptic-study")
    as_dict = json.loads(json.dumps(info.to_dict()))
    assert as_dict["topics"][1]["message_count"] == 3 * SAMPLES
    assert as_dict["metadata"]["session"]["participant"] == "sub-01"


def test_inspect_unfinished_file(sessions):
    writer = sessions.open("a.mcap")
    sessions.write_trial(writer, 0)
    sessions.write_trial(writer, 1, end=False)
    info = inspect_recording(writer.path)
    assert not info.complete and "without a footer" in info.problem
    assert info.topic(STATE).message_count == SAMPLES
    assert info.topic(EVENTS_TOPIC).message_count == 2
    assert info.metadata == {"session": METADATA} and info.attachments == ("protocol.yaml",)
    assert json.dumps(info.to_dict())
    writer.close()


def test_recording_table_renders(sessions):
    console = Console(record=True, width=140)
    console.print(recording_table(inspect_recording(sessions.write("a.mcap"))))
    text = console.export_text()
    for needle in ("complete", EVENTS_TOPIC, STATE, "study.TrialEvent", "900", "protocol.yaml",
                   "participant=sub-01"):
        assert needle in text, needle
    writer = sessions.open("b.mcap")
    console.print(recording_table(inspect_recording(writer.path)))
    assert "incomplete" in console.export_text()
    writer.close()


READERS = [read_topics, inspect_recording, is_complete, lambda p: read_trial(p, 0),
           lambda p: read_attachment(p, "protocol.yaml")]


@pytest.mark.parametrize("read", READERS)
def test_missing_file(tmp_path, read):
    path = tmp_path / "nope.mcap"
    with pytest.raises(RecordingError, match="nope.mcap: cannot read recording") as err:
        read(path)
    assert isinstance(err.value, OSError) and isinstance(err.value, StudyError)


@pytest.mark.parametrize("read", READERS)
def test_directory(tmp_path, read):
    with pytest.raises(RecordingError, match="cannot read recording"):
        read(tmp_path)


@pytest.mark.parametrize("content", [b"", b"PAR1", b"hello, this is not a recording\n" * 40])
@pytest.mark.parametrize("read", READERS)
def test_garbage_file(tmp_path, read, content):
    path = tmp_path / "garbage.mcap"
    path.write_bytes(content)
    with pytest.raises(RecordingError, match="garbage.mcap: not an MCAP recording"):
        read(path)


def test_damaged_chunk(sessions):
    path = sessions.write("a.mcap", compression="none")
    data = bytearray(path.read_bytes())
    # trial 1 at t = 0.1 s (fixed32 trial = 1, double t = 2), inside the second chunk
    at = data.index(b"\x0d\x01\x00\x00\x00\x11" + struct.pack("<d", 0.1))
    data[at + 10] ^= 0x01
    path.write_bytes(bytes(data))
    with pytest.raises(RecordingError, match="CRC"):
        read_topics(path)
    frames = read_topics(path, allow_incomplete=True)
    assert set(frames[STATE].trial) == {0}
    info = inspect_recording(path)
    assert not info.complete and "CRC" in info.problem
    assert is_complete(path)  # the footer and summary are intact; only the chunk is not


def test_missing_attachment(sessions):
    with pytest.raises(RecordingError, match="no attachment named 'x.yaml'"):
        read_attachment(sessions.write("a.mcap"), "x.yaml")


def test_cannot_create(tmp_path):
    with pytest.raises(RecordingError, match="cannot create recording"):
        SessionWriter(tmp_path / "no" / "such" / "dir.mcap", metadata={})
