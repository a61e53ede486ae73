"""Writing and reading back: values, times, counts, determinism, JSON and protobuf validity.

State messages are decoded here by the protobuf library itself (``google.protobuf``, from the
schema's ``FileDescriptorSet``), independently of the recorder's own numpy layout."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from study.recording import (
    EVENTS_TOPIC,
    SessionWriter,
    is_complete,
    read_attachment,
    read_topics,
    read_trial,
)
from tests.helpers import (
    FORCE,
    METADATA,
    PERIOD_NS,
    PROTOCOL,
    SAMPLES,
    STATE,
    Sessions,
)


def _message_class(name: str, descriptor_set: bytes):
    """The protobuf message class ``name`` of a schema, built by the protobuf library."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(descriptor_set).file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def _strict_json(data: bytes):
    def refuse(token):
        raise ValueError(f"non-JSON token {token}")

    return json.loads(data, parse_constant=refuse)


def test_samples_round_trip(sessions):
    path = sessions.write("a.mcap")
    assert is_complete(path)
    frames = read_topics(path)
    assert list(frames) == [EVENTS_TOPIC, STATE, FORCE]
    state = frames[STATE]
    assert list(state.columns) == ["log_time_ns", "trial", "t", "x_m", "v_m_s", "f_n"]
    assert len(state) == 3 * SAMPLES
    for trial in range(3):
        rows = state[state.trial == trial]
        steps = np.arange(SAMPLES)
        np.testing.assert_array_equal(rows.log_time_ns, Sessions.start_ns(trial) + steps * PERIOD_NS)
        np.testing.assert_array_equal(rows.t, steps * PERIOD_NS / 1e9)
        for name, values in Sessions.columns(trial).items():
            np.testing.assert_array_equal(rows[name].to_numpy(), values)  # exact: repr round trip
    assert state.log_time_ns.dtype == np.int64 and state.trial.dtype == np.int64
    assert (state.f_n.dtype, state.t.dtype) == (np.float64, np.float64)
    force = frames[FORCE]
    assert len(force) == 3 * SAMPLES
    np.testing.assert_array_equal(force[force.trial == 2].fz_n, Sessions.force_columns(2)["fz_n"])


def test_events_round_trip(sessions):
    frames = read_topics(sessions.write("a.mcap"))
    events = frames[EVENTS_TOPIC]
    assert len(events) == 6
    assert list(events.event) == ["trial_start", "trial_end"] * 3
    times = [t for k in range(3) for t in (Sessions.start_ns(k), Sessions.end_ns(k))]
    assert list(events.log_time_ns) == times
    end = events.iloc[3]
    expected = Sessions.event("trial_end", 1)
    for key in ("participant", "session", "trial", "condition", "levels", "status", "ratings",
                "seed"):
        assert end[key] == expected[key], key
    assert end["measures"] == {"movement_time_s": 0.5, "peak_force_n": None}  # NaN -> null
    start = events.iloc[0]
    assert pd.isna(start["status"]) and start["ratings"] == {} and start["measures"] == {}


def test_read_trial(sessions):
    path = sessions.write("a.mcap")
    one = read_trial(path, 1)
    assert set(one) == {EVENTS_TOPIC, STATE, FORCE}
    assert len(one[STATE]) == SAMPLES and set(one[STATE].trial) == {1}
    assert list(one[EVENTS_TOPIC].event) == ["trial_start", "trial_end"]
    assert one[STATE].index[0] == 0
    assert all(len(f) == 0 for f in read_trial(path, 9).values())


def test_metadata_and_protocol_attachment(sessions):
    path = sessions.write("a.mcap")
    assert read_attachment(path, "protocol.yaml") == PROTOCOL.encode()
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert [(m.name, m.metadata) for m in reader.iter_metadata()] == [("session", METADATA)]
        (attachment,) = list(reader.iter_attachments())
        assert (attachment.name, attachment.media_type) == ("protocol.yaml", "application/yaml")
        assert (attachment.log_time, attachment.create_time) == (0, 0)


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_same_content_same_bytes(sessions, compression):
    a = sessions.write("a.mcap", compression=compression)
    b = sessions.write("b.mcap", compression=compression)
    assert a.read_bytes() == b.read_bytes()
    assert sessions.write("c.mcap", trials=[0, 1]).read_bytes() != a.read_bytes()


def test_ids_follow_registration_order(sessions):
    writer = sessions.open("a.mcap")
    assert writer.topics == {EVENTS_TOPIC: 1, STATE: 2, FORCE: 3}
    sessions.write_trial(writer, 0)
    writer.close()
    with open(writer.path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert {c.id: (c.topic, c.schema_id) for c in summary.channels.values()} == {
        1: (EVENTS_TOPIC, 1), 2: (STATE, 2), 3: (FORCE, 3)}
    assert [s.name for s in summary.schemas.values()] == [
        "study.TrialEvent", "study.DeviceState", "study.device.force"]


def test_schemas_are_described(sessions):
    """The state schema is a FileDescriptorSet the protobuf library loads: fixed32 trial = 1,
    double t = 2, the fields numbered on in order, each documented with its unit; the events
    schema is a described JSON Schema."""
    from google.protobuf import descriptor_pb2

    writer = sessions.open("a.mcap")
    name, data = writer.schema(STATE)
    assert name == "study.DeviceState"
    message = _message_class(name, data).DESCRIPTOR
    fields = [(f.name, f.number, f.type) for f in message.fields]
    double, fixed32 = message.fields[1].TYPE_DOUBLE, message.fields[0].TYPE_FIXED32
    assert fields == [("trial", 1, fixed32), ("t", 2, double), ("x_m", 3, double),
                      ("v_m_s", 4, double), ("f_n", 5, double)]
    file = descriptor_pb2.FileDescriptorSet.FromString(data).file[0]
    comments = {tuple(loc.path): loc.leading_comments.strip()
                for loc in file.source_code_info.location}
    assert comments[(4, 0, 2, 4)] == "Motor force, N"
    events = json.loads(writer.schema(EVENTS_TOPIC)[1])
    assert events["properties"]["event"]["enum"] == ["trial_start", "trial_end"]
    assert all("description" in p for p in events["properties"].values())
    writer.close()


def test_python_mcap_library_reads_the_file(sessions):
    """mcap's own readers agree: messages through the indexes, CRCs through the stream, and
    the protobuf library decodes the state messages to the values read_topics returns."""
    path = sessions.write("a.mcap", chunk_size=8192)
    frames = read_topics(path)
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        stats = summary.statistics
        assert stats.message_count == 6 + 6 * SAMPLES and stats.chunk_count > 6
        assert stats.channel_message_counts == {1: 6, 2: 3 * SAMPLES, 3: 3 * SAMPLES}
        assert (stats.message_start_time, stats.message_end_time) == (0, Sessions.end_ns(2))
        schema = summary.schemas[2]
        decode = _message_class(schema.name, schema.data).FromString
        state = [(m.log_time, m.publish_time, decode(m.data))
                 for _, _, m in reader.iter_messages(topics=[STATE])]
    assert [t for t, _, _ in state] == list(frames[STATE].log_time_ns)
    assert all(t == p for t, p, _ in state)
    assert [m.x_m for _, _, m in state] == list(frames[STATE].x_m)
    assert [m.trial for _, _, m in state] == list(frames[STATE].trial)
    assert [m.t for _, _, m in state] == list(frames[STATE].t)
    with open(path, "rb") as f:
        records = list(StreamReader(f, validate_crcs=True).records)  # data-section CRC too
    assert sum(type(r).__name__ == "Message" for r in records) == stats.message_count


def test_non_finite_values_round_trip_exactly(sessions):
    """Doubles carry NaN, infinities and -0.0 as they are (the protobuf library decodes the
    same bits, and the events topic, JSON, writes NaN as null)."""
    writer = sessions.open("a.mcap")
    values = np.array([1.5, np.nan, np.inf, -np.inf, -0.0, 1e-300, 1e300])
    columns = {"x_m": values, "v_m_s": values[::-1].copy(), "f_n": np.zeros(values.size)}
    writer.write_samples(STATE, 0, 0, PERIOD_NS, columns)
    name, data = writer.schema(STATE)
    writer.close()
    decode = _message_class(name, data).FromString
    with open(writer.path, "rb") as f:
        raw = [m.data for _, _, m in make_reader(f).iter_messages(topics=[STATE])]
    decoded = np.array([decode(d).x_m for d in raw])
    x = read_topics(writer.path)[STATE].x_m.to_numpy()
    assert x.dtype == np.float64
    assert x.tobytes() == decoded.tobytes() == values.tobytes()  # bit for bit, -0.0 included
    assert math.copysign(1.0, x[4]) == -1.0


def test_all_null_column_is_float(sessions):
    writer = sessions.open("a.mcap")
    nan = np.full(4, np.nan)
    writer.write_samples(STATE, 0, 0, PERIOD_NS, {"x_m": nan, "v_m_s": nan, "f_n": nan})
    writer.close()
    state = read_topics(writer.path)[STATE]
    assert state.x_m.dtype == np.float64 and state.x_m.isna().all()


def test_empty_topics_have_schema_columns(sessions):
    writer = sessions.open("a.mcap")
    writer.close()
    frames = read_topics(writer.path)
    assert list(frames[STATE].columns) == ["log_time_ns", "trial", "t", "x_m", "v_m_s", "f_n"]
    assert len(frames[STATE]) == 0 and len(frames[EVENTS_TOPIC]) == 0


def test_large_trial_splits_into_chunks(sessions):
    writer = sessions.open("a.mcap", chunk_size=4096)
    n = 5000
    x = np.arange(n, dtype=float) / 7
    writer.write_samples(STATE, 0, 10, PERIOD_NS, {"x_m": x, "v_m_s": -x, "f_n": x * x})
    writer.close()
    state = read_topics(writer.path)[STATE]
    np.testing.assert_array_equal(state.x_m, x)
    np.testing.assert_array_equal(state.log_time_ns, 10 + np.arange(n) * PERIOD_NS)


def test_numpy_scalars_in_events(sessions):
    writer = sessions.open("a.mcap")
    event = Sessions.event("trial_end", 0)
    event.update(trial=np.int64(0), seed=np.uint32(5),
                 measures={"a": np.float32(0.5), "b": np.float64(np.inf)},
                 ratings={"stiffness": np.int16(3)})
    writer.write_event(5, event)
    writer.close()
    (row,) = read_topics(writer.path)[EVENTS_TOPIC].to_dict("records")
    assert row["seed"] == 5 and row["measures"] == {"a": 0.5, "b": None}
    assert row["ratings"] == {"stiffness": 3}


@pytest.mark.parametrize("change, message", [
    (lambda e: e.pop("seed"), "missing seed"),
    (lambda e: e.update(extra=1), "unknown extra"),
    (lambda e: e.update(event="trial_middle"), "must be one of"),
    (lambda e: e.update(trial="3"), "trial must be an integer"),
    (lambda e: e.update(levels={"wall": 3}), "levels: values must be strings"),
    (lambda e: e.update(ratings={"q": 2.5}), "ratings: values must be integers"),
    (lambda e: e.update(status=3), "status must be a string or null"),
])
def test_bad_events_are_refused(sessions, change, message):
    writer = sessions.open("a.mcap")
    event = Sessions.event("trial_end", 0)
    change(event)
    with pytest.raises(ValueError, match=message):
        writer.write_event(0, event)
    writer.close()


def test_bad_samples_are_refused(sessions):
    writer = sessions.open("a.mcap")
    good = Sessions.columns(0)
    with pytest.raises(ValueError, match="missing: f_n"):
        writer.write_samples(STATE, 0, 0, PERIOD_NS, {k: good[k] for k in ("x_m", "v_m_s")})
    with pytest.raises(ValueError, match="unknown: y"):
        writer.write_samples(STATE, 0, 0, PERIOD_NS, {**good, "y": good["x_m"]})
    with pytest.raises(ValueError, match="one length"):
        writer.write_samples(STATE, 0, 0, PERIOD_NS, {**good, "f_n": good["f_n"][:-1]})
    with pytest.raises(ValueError, match="not registered"):
        writer.write_samples("/nope", 0, 0, PERIOD_NS, good)
    with pytest.raises(ValueError, match="not a state topic"):
        writer.write_samples(EVENTS_TOPIC, 0, 0, PERIOD_NS, good)
    with pytest.raises(ValueError, match="period_ns > 0"):
        writer.write_samples(STATE, 0, 0, 0, good)
    with pytest.raises(ValueError, match="reserved"):
        writer.add_state_topic("/other", [("t", "time")])
    with pytest.raises(ValueError, match="already registered"):
        writer.add_state_topic(STATE, [("a", "b")])
    assert writer.write_samples(STATE, 0, 0, PERIOD_NS, {k: v[:0] for k, v in good.items()}) == 0
    writer.close()
    with pytest.raises(ValueError, match="closed"):
        writer.write_samples(STATE, 0, 0, PERIOD_NS, good)
    writer.close()  # twice is fine


def test_metadata_must_be_text(tmp_path):
    with pytest.raises(TypeError, match="str to str"):
        SessionWriter(tmp_path / "a.mcap", metadata={"session": 1})


def test_state_messages_are_the_protobuf_librarys_own_encoding(sessions):
    """Reference: the protobuf library's serialisation. For non-zero values (proto3 leaves out
    fields at their default, zero) it writes the recorder's messages byte for byte."""
    writer = sessions.open("a.mcap")
    columns = {"x_m": np.array([0.25, -1e-9]), "v_m_s": np.array([3.0, np.nan]),
               "f_n": np.array([-np.inf, 7.5])}
    writer.write_samples(STATE, 3, 0, PERIOD_NS, columns)
    name, data = writer.schema(STATE)
    writer.close()
    cls = _message_class(name, data)
    with open(writer.path, "rb") as f:
        raw = [m.data for _, _, m in make_reader(f).iter_messages(topics=[STATE])]
    second = cls(trial=3, t=PERIOD_NS / 1e9, x_m=-1e-9, v_m_s=np.nan, f_n=7.5)
    assert raw[1] == second.SerializeToString()
    first = cls(trial=3, t=0.0, x_m=0.25, v_m_s=3.0, f_n=-np.inf)
    assert cls.FromString(raw[0]) == first  # t = 0 is written (fixed layout); proto3 omits it
    assert len(raw[0]) == len(first.SerializeToString()) + 9


def test_other_protobuf_shapes_are_not_read_as_state_messages():
    """Reference: descriptors built by the protobuf library. Only the recorder's layout (fixed32
    trial = 1, double t = 2, doubles from 3 on) is decoded; any other message shape is left to
    raw bytes, and a message of the wrong length or tags is refused, not misread."""
    from google.protobuf import descriptor_pb2

    from study.recording.protobuf import StateLayout, parse_state_descriptor, state_descriptor

    good = state_descriptor("lab.Sample", [("x_m", "m")])
    assert parse_state_descriptor(good, "lab.Sample") == ("x_m",)
    assert parse_state_descriptor(good, "lab.Other") is None
    fds = descriptor_pb2.FileDescriptorSet.FromString(good)
    fds.file[0].message_type[0].field[2].number = 7  # a gap in the numbering
    assert parse_state_descriptor(fds.SerializeToString(), "lab.Sample") is None
    fds = descriptor_pb2.FileDescriptorSet.FromString(good)
    fds.file[0].message_type[0].field[1].type = descriptor_pb2.FieldDescriptorProto.TYPE_FLOAT
    assert parse_state_descriptor(fds.SerializeToString(), "lab.Sample") is None
    layout = StateLayout(("x_m",))
    message = layout.encode(1, np.array([0.5]), [np.array([2.0])])[0]
    with pytest.raises(ValueError, match="bytes"):
        layout.decode([message[:-1]])
    with pytest.raises(ValueError, match="field 3"):
        layout.decode([message[:14] + b"\x21" + message[15:]])  # field 4 where 3 belongs
