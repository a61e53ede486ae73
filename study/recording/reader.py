"""Read session recordings back, finished or not.

Every function here reads the file front to back (records, then the records inside each chunk)
instead of trusting the summary at its end, so the same code serves finished files and files
whose writer died: with ``allow_incomplete=True`` reading stops quietly at the first record that
is cut off or damaged, keeping every complete chunk before it. Chunk CRCs and, where the writer
stored one, the data-section CRC are checked on the way.

Times are the recording's session time in nanoseconds.
"""

from __future__ import annotations

import io
import json
import os
import struct
import zlib
from collections import defaultdict
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    Channel,
    Chunk,
    DataEnd,
    Header,
    Message,
    Metadata,
    Schema,
)
from mcap.well_known import MessageEncoding, SchemaEncoding
from rich.console import Group, RenderableType
from rich.table import Table
from rich.text import Text

from study.errors import RecordingError
from study.recording.protobuf import StateLayout, parse_state_descriptor
from study.recording.writer import SessionWriter

if TYPE_CHECKING:  # (pandas takes 0.3 s to import: a run writes recordings, reads none)
    import pandas as pd

__all__ = [
    "TopicInfo",
    "RecordingInfo",
    "read_topics",
    "read_trial",
    "read_attachment",
    "is_complete",
    "copy_messages",
    "inspect_recording",
    "recording_table",
]

_MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")
_FOOTER = struct.Struct("<BQQQI")
_FOOTER_CRC_PREFIX = 1 + 8 + 8 + 8
_OP_MESSAGE = int(Opcode.MESSAGE)
_OP_CHANNEL = int(Opcode.CHANNEL)
_OP_SCHEMA = int(Opcode.SCHEMA)
_OP_FOOTER = int(Opcode.FOOTER)
_OP_HEADER = int(Opcode.HEADER)
_OP_CHUNK = int(Opcode.CHUNK)
_OP_DATA_END = int(Opcode.DATA_END)
_OP_METADATA = int(Opcode.METADATA)
_OP_ATTACHMENT = int(Opcode.ATTACHMENT)
# What the mcap stream reader raises on a cut-off or garbled record.
_DAMAGE = (McapError, struct.error, ValueError, UnicodeDecodeError, KeyError, IndexError,
           OverflowError)


class _Damaged(Exception):
    """A record that is cut off or fails its checks."""


@dataclass
class _Batch:
    """Messages of one chunk (or one loose message record), in file order."""

    channel_ids: list[int] = field(default_factory=list)
    sequences: list[int] = field(default_factory=list)
    log_times: list[int] = field(default_factory=list)
    publish_times: list[int] = field(default_factory=list)
    data: list[bytes] = field(default_factory=list)


class _Scan:
    """One front-to-back pass over a recording.

    Iterate :meth:`batches` to the end; then ``complete`` tells whether the footer and the
    closing magic were reached, and ``problem`` why reading stopped early otherwise.
    """

    def __init__(self, path: str | os.PathLike[str], *, allow_incomplete: bool,
                 messages: bool = True) -> None:
        self.path = Path(path)
        self.allow_incomplete = allow_incomplete
        self.messages = messages
        self.header: Header | None = None
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: list[Attachment] = []
        self.chunk_count = 0
        self.size = 0
        self.complete = False
        self.problem: str | None = None

    def batches(self) -> Iterator[_Batch]:
        """Yield the messages chunk by chunk, recording everything else on ``self``."""
        try:
            file = open(self.path, "rb")
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot read recording: "
                                 f"{exc.strerror or exc}") from exc
        with file:
            try:
                self.size = os.fstat(file.fileno()).st_size
                if file.read(len(_MAGIC)) != _MAGIC:
                    raise RecordingError(f"{self.path}: not an MCAP recording (it does not "
                                         "start with the MCAP magic bytes)")
                yield from self._records(file)
            except OSError as exc:
                if isinstance(exc, RecordingError):
                    raise
                raise RecordingError(f"{self.path}: cannot read recording: "
                                     f"{exc.strerror or exc}") from exc

    def _records(self, file: BinaryIO) -> Iterator[_Batch]:
        # Our own record loop rather than mcap's StreamReader: that one parses every message
        # index entry with several Python calls, which costs more than the messages.
        read = file.read
        position = len(_MAGIC)
        data_crc: int | None = zlib.crc32(_MAGIC)  # None once past the data section
        while True:
            head = read(_RECORD_HEAD.size)
            if len(head) < _RECORD_HEAD.size:
                self._stop("the file ends without a footer" if not head
                           else "the file ends inside a record", position)
                return
            opcode, length = _RECORD_HEAD.unpack(head)
            if length > self.size - position - len(head):
                self._stop("the file ends inside a record", position)
                return
            body = read(length)
            if len(body) < length:  # pragma: no cover - the file shrank while being read
                self._stop("the file ends inside a record", position)
                return
            try:
                if opcode == _OP_DATA_END and data_crc is not None:
                    expected = DataEnd.read(_stream(body)).data_section_crc
                    if expected not in (0, data_crc):
                        raise _Damaged("the data section fails its CRC check")
                    data_crc = None
                elif data_crc is not None:
                    data_crc = zlib.crc32(body, zlib.crc32(head, data_crc))
                if opcode == _OP_FOOTER:
                    if read(len(_MAGIC)) != _MAGIC:
                        raise _Damaged("the footer is not followed by the closing magic")
                    self.complete = True
                    return
                batch = self._take(opcode, body, summary=data_crc is None)
            except (_Damaged, *_DAMAGE) as exc:
                self._stop(_reason(exc), position)
                return
            position += len(head) + length
            if batch is not None:
                yield batch

    def _take(self, opcode: int, body: bytes, *, summary: bool) -> _Batch | None:
        if self.header is None:
            if opcode != _OP_HEADER:
                raise RecordingError(f"{self.path}: not an MCAP recording (its first record "
                                     "is not a header)")
            self.header = Header.read(_stream(body))
            return None
        if opcode == _OP_SCHEMA:
            schema = Schema.read(_stream(body))
            self.schemas.setdefault(schema.id, schema)
        elif opcode == _OP_CHANNEL:
            channel = Channel.read(_stream(body))
            self.channels.setdefault(channel.id, channel)
        elif summary:
            pass  # indexes and statistics repeat what the data section said
        elif opcode == _OP_CHUNK:
            batch = self._chunk(Chunk.read(_stream(body))) if self.messages else None
            self.chunk_count += 1
            return batch
        elif opcode == _OP_MESSAGE:
            message = Message.read(_stream(body), len(body))
            if message.channel_id not in self.channels:
                raise _Damaged(f"a message refers to unknown channel {message.channel_id}")
            if self.messages:
                return _Batch([message.channel_id], [message.sequence], [message.log_time],
                              [message.publish_time], [message.data])
        elif opcode == _OP_METADATA:
            metadata = Metadata.read(_stream(body))
            self.metadata[metadata.name] = dict(metadata.metadata)
        elif opcode == _OP_ATTACHMENT:
            attachment = Attachment.read(_stream(body))
            crc_at = len(body) - 4
            stored = struct.unpack_from("<I", body, crc_at)[0]
            if stored != 0 and zlib.crc32(body[:crc_at]) != stored:
                raise _Damaged(f"attachment {attachment.name} fails its CRC check")
            self.attachments.append(attachment)
        return None

    def _chunk(self, chunk: Chunk) -> _Batch:
        data = _decompress(chunk, self.path)
        if len(data) != chunk.uncompressed_size:
            raise _Damaged(f"a chunk holds {len(data)} bytes instead of "
                           f"{chunk.uncompressed_size}")
        if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
            raise _Damaged("a chunk fails its CRC check")
        batch = _Batch()
        ids, seqs, logs, pubs, datas = (batch.channel_ids, batch.sequences, batch.log_times,
                                        batch.publish_times, batch.data)
        head, message_head = _RECORD_HEAD.unpack_from, _MESSAGE_HEAD.unpack_from
        channels = self.channels
        offset, end = 0, len(data)
        while offset < end:
            opcode, length = head(data, offset)
            start = offset + 9
            offset = start + length
            if offset > end:
                raise _Damaged("a record overruns its chunk")
            if opcode == _OP_MESSAGE:
                if length < 22:
                    raise _Damaged("a message record is too short")
                channel_id, sequence, log_time, publish_time = message_head(data, start)
                if channel_id not in channels:
                    raise _Damaged(f"a message refers to unknown channel {channel_id}")
                ids.append(channel_id)
                seqs.append(sequence)
                logs.append(log_time)
                pubs.append(publish_time)
                datas.append(data[start + 22:offset])
            elif opcode == _OP_CHANNEL:
                channel = Channel.read(_stream(data[start:offset]))
                channels.setdefault(channel.id, channel)
            elif opcode == _OP_SCHEMA:
                schema = Schema.read(_stream(data[start:offset]))
                self.schemas.setdefault(schema.id, schema)
        return batch

    def _stop(self, reason: str, good_end: int) -> None:
        self.problem = (f"unfinished or damaged after byte {good_end} of {self.size}: "
                        f"{reason}")
        if not self.allow_incomplete:
            raise RecordingError(f"{self.path}: recording is {self.problem} (read it with "
                                 "allow_incomplete=True to keep the complete chunks before "
                                 "that)")

    def topic_of(self, channel_id: int) -> str:
        return self.channels[channel_id].topic

    def schema_of(self, channel_id: int) -> Schema | None:
        return self.schemas.get(self.channels[channel_id].schema_id)


def _stream(body: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(body))


def _reason(exc: BaseException) -> str:
    if isinstance(exc, EndOfFile):
        return "the file ends inside a record"
    text = str(exc)
    return text if text else type(exc).__name__


def _decompress(chunk: Chunk, path: Path) -> bytes:
    if chunk.compression == "":
        return chunk.data
    try:
        if chunk.compression == "zstd":
            import zstandard

            return zstandard.ZstdDecompressor().decompress(
                chunk.data, max_output_size=chunk.uncompressed_size)
        if chunk.compression == "lz4":
            import lz4.frame

            return lz4.frame.decompress(chunk.data)
    except ImportError as exc:
        raise RecordingError(f"{path}: reading {chunk.compression} chunks needs the "
                             f"{exc.name} package") from exc
    except Exception as exc:
        raise _Damaged(f"a {chunk.compression} chunk cannot be decompressed ({exc})") from exc
    raise RecordingError(f"{path}: unsupported chunk compression {chunk.compression!r}")


# -- messages as tables --------------------------------------------------------------------


def _schema_properties(schema: Schema | None) -> dict[str, Any]:
    if schema is None or schema.encoding != SchemaEncoding.JSONSchema:
        return {}
    try:
        parsed = json.loads(schema.data)
    except ValueError:
        return {}
    properties = parsed.get("properties") if isinstance(parsed, dict) else None
    return properties if isinstance(properties, dict) else {}


def _is_number(prop: Any) -> bool:
    if not isinstance(prop, dict):
        return False
    kinds = prop.get("type")
    kinds = [kinds] if isinstance(kinds, str) else kinds if isinstance(kinds, list) else []
    return "number" in kinds and all(k in ("number", "null") for k in kinds)


def _state_frame(path: Path, topic: str, fields: tuple[str, ...], times: np.ndarray,
                 datas: list[bytes]) -> pd.DataFrame:
    """The table of a protobuf state topic: ``log_time_ns``, ``trial`` (int64), ``t`` and the
    fields (float64)."""
    import pandas as pd

    try:
        records = StateLayout(fields).decode(datas)
    except ValueError as exc:
        raise RecordingError(f"{path}: {topic}: {exc}") from exc
    columns: dict[str, np.ndarray] = {"log_time_ns": times,
                                      "trial": records["trial"].astype(np.int64)}
    for name in ("t", *fields):
        columns[name] = records[name].astype(np.float64)
    return pd.DataFrame(columns)


def _frame(path: Path, topic: str, encoding: str, schema: Schema | None,
           log_times: list[int], datas: list[bytes]) -> pd.DataFrame:
    import pandas as pd

    times = np.asarray(log_times, dtype=np.int64)
    if encoding == MessageEncoding.Protobuf and schema is not None \
            and schema.encoding == SchemaEncoding.Protobuf:
        fields = parse_state_descriptor(schema.data, schema.name)
        if fields is not None:
            return _state_frame(path, topic, fields, times, datas)
    if encoding != MessageEncoding.JSON:
        return pd.DataFrame({"log_time_ns": times, "data": pd.Series(datas, dtype=object)})
    properties = _schema_properties(schema)
    try:
        records = json.loads(b"[" + b",".join(datas) + b"]")
    except ValueError:
        for log_time, data in zip(log_times, datas):
            try:
                json.loads(data)
            except ValueError as exc:
                raise RecordingError(f"{path}: {topic}: the message at {log_time} ns is not "
                                     f"valid JSON ({exc})") from exc
        raise  # pragma: no cover - one message must have failed
    if not all(type(r) is dict for r in records):
        raise RecordingError(f"{path}: {topic}: messages must be JSON objects")
    frame = pd.DataFrame.from_records(records) if records else pd.DataFrame(
        columns=list(properties))
    order = [p for p in properties if p in frame.columns]
    frame = frame[order + [c for c in frame.columns if c not in properties]]
    for name in order:
        if _is_number(properties[name]):
            frame[name] = frame[name].astype("float64")
    frame.insert(0, "log_time_ns", times)
    return frame


def read_topics(path: str | os.PathLike[str], *, allow_incomplete: bool = False,
                topics: Iterable[str] | None = None) -> dict[str, pd.DataFrame]:
    """Read every message of a recording into one table per topic.

    Parameters
    ----------
    path : str or os.PathLike
        The recording.
    allow_incomplete : bool
        Read a file whose writer did not finish it (no footer), keeping every complete
        chunk; by default such a file raises :class:`RecordingError`.
    topics : iterable of str, optional
        Only these topics (default: all).

    Returns
    -------
    dict of str to pandas.DataFrame
        One table per topic, in channel order, rows in file order: ``log_time_ns`` (int64, ns)
        then one column per field. A state topic (protobuf, :mod:`study.recording.protobuf`)
        has ``trial`` (int64), ``t`` and its fields (float64, NaN and infinities as written). A
        JSON topic has one column per JSON field: ``number`` fields of the schema are float64
        (``null`` read as NaN); nested objects (event ``levels``, ``ratings``, ``measures``)
        stay dicts. Other topics get a ``data`` column of raw bytes.

    Raises
    ------
    RecordingError
        If the file cannot be read, is not an MCAP file, is unfinished or damaged (unless
        ``allow_incomplete``), or holds a message that is not valid JSON or not in its state
        topic's layout.
    """
    scan = _Scan(path, allow_incomplete=allow_incomplete)
    wanted = None if topics is None else set(topics)
    times: dict[int, list[int]] = defaultdict(list)
    datas: dict[int, list[bytes]] = defaultdict(list)
    for batch in scan.batches():
        for channel_id, log_time, data in zip(batch.channel_ids, batch.log_times, batch.data):
            times[channel_id].append(log_time)
            datas[channel_id].append(data)
    out: dict[str, pd.DataFrame] = {}
    by_topic: dict[str, list[int]] = defaultdict(list)
    for channel_id, channel in sorted(scan.channels.items()):
        if wanted is None or channel.topic in wanted:
            by_topic[channel.topic].append(channel_id)
    for topic, ids in by_topic.items():
        channel = scan.channels[ids[0]]
        if len(ids) == 1:
            log_times, payloads = times[ids[0]], datas[ids[0]]
        else:  # several channels on one topic: keep the merged rows in time order
            merged = sorted((t, i, d) for cid in ids for i, (t, d)
                            in enumerate(zip(times[cid], datas[cid])))
            log_times = [t for t, _, _ in merged]
            payloads = [d for _, _, d in merged]
        out[topic] = _frame(scan.path, topic, channel.message_encoding,
                            scan.schema_of(ids[0]), log_times, payloads)
    return out


def read_trial(path: str | os.PathLike[str], trial: int, *,
               allow_incomplete: bool = False) -> dict[str, pd.DataFrame]:
    """Read the messages of one trial, one table per topic.

    Parameters
    ----------
    path : str or os.PathLike
        The recording.
    trial : int
        Trial number (the ``trial`` field of the messages).
    allow_incomplete : bool
        As for :func:`read_topics`.

    Returns
    -------
    dict of str to pandas.DataFrame
        The tables of :func:`read_topics` restricted to rows with ``trial == trial``, index
        reset. Topics whose messages have no ``trial`` field are left out.
    """
    frames = read_topics(path, allow_incomplete=allow_incomplete)
    return {topic: frame[frame["trial"] == trial].reset_index(drop=True)
            for topic, frame in frames.items() if "trial" in frame.columns}


def read_attachment(path: str | os.PathLike[str], name: str) -> bytes:
    """Data of a named attachment (e.g. ``protocol.yaml``), also from an unfinished file.

    Raises
    ------
    RecordingError
        If the file cannot be read or has no such attachment.
    """
    scan = _Scan(path, allow_incomplete=True, messages=False)
    for _ in scan.batches():
        pass
    for attachment in scan.attachments:
        if attachment.name == name:
            return attachment.data
    names = ", ".join(a.name for a in scan.attachments) or "none"
    raise RecordingError(f"{scan.path}: no attachment named {name!r} (attachments: {names})")


def is_complete(path: str | os.PathLike[str]) -> bool:
    """Whether a recording was finished: it ends with a valid footer and closing magic, and
    the summary matches the footer's CRC.

    Raises
    ------
    RecordingError
        If the file cannot be read or does not start like an MCAP file.
    """
    path = Path(path)
    try:
        with open(path, "rb") as file:
            size = os.fstat(file.fileno()).st_size
            if file.read(len(_MAGIC)) != _MAGIC:
                raise RecordingError(f"{path}: not an MCAP recording (it does not start with "
                                     "the MCAP magic bytes)")
            tail = _FOOTER.size + len(_MAGIC)
            if size < len(_MAGIC) + tail:
                return False
            footer_at = size - tail
            file.seek(footer_at)
            raw = file.read(tail)
            if raw[_FOOTER.size:] != _MAGIC:
                return False
            opcode, length, summary_start, offsets_start, crc = _FOOTER.unpack(
                raw[:_FOOTER.size])
            if opcode != _OP_FOOTER or length != _FOOTER.size - 9:
                return False
            if summary_start and not len(_MAGIC) < summary_start <= footer_at:
                return False
            if offsets_start and not (summary_start or 0) <= offsets_start <= footer_at:
                return False
            if crc == 0:
                return True
            begin = summary_start or footer_at
            file.seek(begin)
            summary = file.read(footer_at - begin)
            return zlib.crc32(raw[:_FOOTER_CRC_PREFIX], zlib.crc32(summary)) == crc
    except OSError as exc:
        if isinstance(exc, RecordingError):
            raise
        raise RecordingError(f"{path}: cannot read recording: {exc.strerror or exc}") from exc


def copy_messages(src_path: str | os.PathLike[str], writer: SessionWriter,
                  before_ns: int) -> int:
    """Copy the messages logged before a time from a (possibly unfinished) recording.

    Used to repair an interrupted recording on resume: open a new :class:`SessionWriter`,
    register the same state topics, copy the messages before the interrupted trial, then go
    on writing.

    Parameters
    ----------
    src_path : str or os.PathLike
        The recording to copy from; its complete chunks are read (see ``allow_incomplete`` of
        :func:`read_topics`).
    writer : SessionWriter
        An open writer to a different file with every topic of the source registered under
        the same name and schema. Channel ids may differ: messages are mapped by topic.
    before_ns : int
        Messages with ``log_time < before_ns`` (ns) are copied, in file order, with their
        data bytes, log and publish times and sequence numbers unchanged.

    Returns
    -------
    int
        Number of messages copied. The writer's chunk is then closed and synced
        (:meth:`SessionWriter.end_trial`), so the copy is durable.

    Raises
    ------
    RecordingError
        If the source cannot be read, or a copied topic is not registered in ``writer`` or
        has another schema there.
    """
    src = Path(src_path)
    if src.exists() and writer.path.exists() and os.path.samefile(src, writer.path):
        raise RecordingError(f"{src}: cannot copy a recording onto itself")
    scan = _Scan(src, allow_incomplete=True)
    registered = writer.topics
    checked: set[int] = set()
    count = 0
    for batch in scan.batches():
        keep = [i for i, t in enumerate(batch.log_times) if t < before_ns]
        # Runs of consecutive messages of one channel are written in one call, in file order.
        run_start = 0
        while run_start < len(keep):
            channel_id = batch.channel_ids[keep[run_start]]
            run_end = run_start + 1
            while run_end < len(keep) and batch.channel_ids[keep[run_end]] == channel_id:
                run_end += 1
            if channel_id not in checked:
                _check_same_schema(scan, channel_id, writer, registered)
                checked.add(channel_id)
            rows = keep[run_start:run_end]
            writer.write_messages(scan.topic_of(channel_id),
                                  [batch.log_times[i] for i in rows],
                                  [batch.data[i] for i in rows],
                                  publish_times_ns=[batch.publish_times[i] for i in rows],
                                  sequences=[batch.sequences[i] for i in rows])
            count += len(rows)
            run_start = run_end
    writer.end_trial()
    return count


def _check_same_schema(scan: _Scan, channel_id: int, writer: SessionWriter,
                       registered: dict[str, int]) -> None:
    topic = scan.topic_of(channel_id)
    if topic not in registered:
        raise RecordingError(f"{scan.path}: topic {topic} is not registered in the new "
                             f"recording {writer.path}")
    schema = scan.schema_of(channel_id)
    name, data = writer.schema(topic)
    if schema is None or schema.name != name or schema.data != data:
        raise RecordingError(f"{scan.path}: topic {topic} has another schema than the one "
                             f"registered in the new recording {writer.path}")


# -- inspection ----------------------------------------------------------------------------


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a recording.

    Attributes
    ----------
    topic : str
        Topic name.
    message_encoding : str
        Encoding of its messages (``json``).
    schema_name : str
        Name of its schema (``""`` if none).
    schema_encoding : str
        Encoding of its schema (``jsonschema``; ``""`` if none).
    message_count : int
        Number of messages read.
    start_ns, end_ns : int or None
        Log time of its first and last message (ns); ``None`` without messages.
    """

    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    message_count: int
    start_ns: int | None
    end_ns: int | None


@dataclass(frozen=True)
class RecordingInfo:
    """What a recording holds, from :func:`inspect_recording`.

    Attributes
    ----------
    path : str
        The file.
    complete : bool
        Whether the file was finished (footer and closing magic reached).
    size_bytes : int
        File size (bytes).
    profile, library : str
        From the MCAP header; empty if the header could not be read.
    chunk_count : int
        Number of complete chunks.
    message_count : int
        Number of messages in those chunks.
    start_ns, end_ns : int or None
        Earliest and latest message log time (ns); ``None`` without messages.
    topics : tuple of TopicInfo
        The topics, in channel-id order.
    metadata : dict of str to dict of str to str
        Metadata records by name (e.g. ``session``).
    attachments : tuple of str
        Attachment names, in file order (e.g. ``protocol.yaml``).
    problem : str or None
        Why reading stopped early for an unfinished or damaged file; ``None`` otherwise.
    """

    path: str
    complete: bool
    size_bytes: int
    profile: str
    library: str
    chunk_count: int
    message_count: int
    start_ns: int | None
    end_ns: int | None
    topics: tuple[TopicInfo, ...]
    metadata: dict[str, dict[str, str]]
    attachments: tuple[str, ...]
    problem: str | None

    @property
    def duration_s(self) -> float:
        """Time from the first to the last message (s); 0 without messages."""
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) / 1e9

    def topic(self, name: str) -> TopicInfo:
        """The :class:`TopicInfo` of a topic by name."""
        for info in self.topics:
            if info.topic == name:
                return info
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-serialisable form (lists for tuples, ``None`` kept)."""
        return {
            "path": self.path,
            "complete": self.complete,
            "size_bytes": self.size_bytes,
            "profile": self.profile,
            "library": self.library,
            "chunk_count": self.chunk_count,
            "message_count": self.message_count,
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "duration_s": self.duration_s,
            "topics": [asdict(t) for t in self.topics],
            "metadata": {name: dict(data) for name, data in self.metadata.items()},
            "attachments": list(self.attachments),
            "problem": self.problem,
        }


def inspect_recording(path: str | os.PathLike[str]) -> RecordingInfo:
    """Describe a recording, finished or not, reading (and checking) every chunk.

    Raises
    ------
    RecordingError
        If the file cannot be read or is not an MCAP file. An unfinished or damaged file is
        described, with ``complete=False`` and the reason in ``problem``.
    """
    scan = _Scan(path, allow_incomplete=True)
    counts: dict[int, int] = defaultdict(int)
    firsts: dict[int, int] = {}
    lasts: dict[int, int] = {}
    for batch in scan.batches():
        ids = np.asarray(batch.channel_ids, dtype=np.int64)
        times = np.asarray(batch.log_times, dtype=np.uint64)
        for channel_id in np.unique(ids).tolist():
            mine = times[ids == channel_id]
            counts[channel_id] += int(mine.size)
            low, high = int(mine.min()), int(mine.max())
            firsts[channel_id] = min(firsts.get(channel_id, low), low)
            lasts[channel_id] = max(lasts.get(channel_id, high), high)
    topics = []
    for channel_id, channel in sorted(scan.channels.items()):
        schema = scan.schema_of(channel_id)
        topics.append(TopicInfo(
            topic=channel.topic, message_encoding=channel.message_encoding,
            schema_name=schema.name if schema else "",
            schema_encoding=schema.encoding if schema else "",
            message_count=counts.get(channel_id, 0),
            start_ns=firsts.get(channel_id), end_ns=lasts.get(channel_id)))
    return RecordingInfo(
        path=str(scan.path), complete=scan.complete, size_bytes=scan.size,
        profile=scan.header.profile if scan.header else "",
        library=scan.header.library if scan.header else "",
        chunk_count=scan.chunk_count, message_count=sum(counts.values()),
        start_ns=min(firsts.values()) if firsts else None,
        end_ns=max(lasts.values()) if lasts else None,
        topics=tuple(topics), metadata=dict(scan.metadata),
        attachments=tuple(a.name for a in scan.attachments), problem=scan.problem)


def _seconds(ns: int | None) -> str:
    return "-" if ns is None else f"{ns / 1e9:.3f}"


def recording_table(info: RecordingInfo) -> RenderableType:
    """Terminal view of a :class:`RecordingInfo`: an overview and a table of topics.

    Returns
    -------
    rich.console.RenderableType
        A group of two tables, for ``rich.console.Console.print``.
    """
    overview = Table.grid(padding=(0, 2))
    overview.add_column(style="bold")
    overview.add_column()
    status = (Text("complete", style="green") if info.complete
              else Text(f"incomplete ({info.problem})", style="red"))
    overview.add_row("file", info.path)
    overview.add_row("status", status)
    overview.add_row("size", f"{info.size_bytes:,} bytes in {info.chunk_count} chunks")
    overview.add_row("messages", f"{info.message_count:,} over {info.duration_s:.3f} s "
                                 f"({_seconds(info.start_ns)} to {_seconds(info.end_ns)} s)")
    for name, data in info.metadata.items():
        overview.add_row(f"metadata {name}",
                         ", ".join(f"{k}={v}" for k, v in data.items()) or "-")
    overview.add_row("attachments", ", ".join(info.attachments) or "-")

    topics = Table(title="Topics", title_justify="left")
    topics.add_column("topic")
    topics.add_column("messages", justify="right")
    topics.add_column("encoding")
    topics.add_column("schema")
    topics.add_column("start (s)", justify="right")
    topics.add_column("end (s)", justify="right")
    for t in info.topics:
        schema = f"{t.schema_name} ({t.schema_encoding})" if t.schema_name else "-"
        topics.add_row(t.topic, f"{t.message_count:,}", t.message_encoding, schema,
                       _seconds(t.start_ns), _seconds(t.end_ns))
    return Group(overview, topics)
