"""Reading bags written by the recorder (or by rosbag2's MCAP plugin).

A bag is given as its folder or its .mcap file. A file whose recording was killed has no
summary: it is then read front to back, every complete record is returned, and the reader
reports it as truncated with the error that ended the read.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from mcap.reader import NonSeekingReader, SeekingReader
from mcap_ros2.decoder import DecoderFactory


class BagError(RuntimeError):
    """The path is not a readable bag."""


def resolve_mcap(path: str | Path) -> Path:
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("*.mcap"))
        if not files:
            raise BagError(f"{path}: folder holds no .mcap file")
        return files[0]
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    return path


@dataclass
class BagMessage:
    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    qos_yaml: str = ""
    decoded: object = None


@dataclass
class BagReader:
    """Iterate a bag's messages in file order (``messages()``); after a complete pass,
    ``truncated`` tells whether the file ended early and ``truncation_error`` why."""

    path: Path
    truncated: bool = False
    truncation_error: str = ""
    _decoders: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.path = resolve_mcap(self.path)
        with open(self.path, "rb") as f:
            magic = f.read(8)
        if magic != b"\x89MCAP0\r\n":
            raise BagError(f"{self.path}: not an MCAP file (bad magic bytes)")

    def summary(self):
        """The file's MCAP summary (channels, schemas, statistics), or None without one."""
        with open(self.path, "rb") as stream:
            try:
                return SeekingReader(stream).get_summary()
            except Exception:  # noqa: BLE001 - no usable summary: the caller scans the records
                return None

    def _has_summary(self, stream) -> bool:
        try:
            return SeekingReader(stream).get_summary() is not None
        except Exception:  # noqa: BLE001 - any failure means: read it front to back
            return False

    def messages(self, topics: list[str] | None = None, decode: bool = False,
                 log_time_order: bool = False) -> Iterator[BagMessage]:
        """The messages one at a time (constant memory). ``log_time_order``: by log time (a closed
        bag, through its chunk index); a bag without a summary is read in file order, which is
        the recorder's receive order."""
        self.truncated, self.truncation_error = False, ""
        with open(self.path, "rb") as stream:
            if self._has_summary(stream):
                stream.seek(0)
                source = SeekingReader(stream).iter_messages(topics=topics, log_time_order=log_time_order)
                yield from self._wrap(source, decode)
                return
            stream.seek(0)
            source = NonSeekingReader(stream).iter_messages(topics=topics, log_time_order=False)
            try:
                yield from self._wrap(source, decode)
            except Exception as exc:  # noqa: BLE001 - a cut record ends a truncated file
                self.truncated = True
                self.truncation_error = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
            else:
                # no summary but every record complete: the footer or summary itself was lost
                self.truncated = True
                self.truncation_error = self.truncation_error or "file has no summary section (recording not closed)"

    def _wrap(self, source, decode: bool) -> Iterator[BagMessage]:
        for schema, channel, message in source:
            msg = BagMessage(
                topic=channel.topic,
                type_name=schema.name if schema else "",
                log_time_ns=message.log_time,
                publish_time_ns=message.publish_time,
                data=message.data,
                qos_yaml=channel.metadata.get("offered_qos_profiles", ""),
            )
            if decode:
                msg.decoded = self._decoder(schema)(message.data)
            yield msg

    def _decoder(self, schema):
        if schema.id not in self._decoders:
            self._decoders[schema.id] = DecoderFactory().decoder_for("cdr", schema)
        return self._decoders[schema.id]


@dataclass
class TopicInfo:
    type_name: str
    count: int = 0


@dataclass
class BagInfo:
    path: Path
    topics: dict[str, TopicInfo]
    message_count: int
    start_ns: int
    end_ns: int
    truncated: bool
    truncation_error: str

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9 if self.message_count else 0.0

    def format(self) -> str:
        lines = [
            f"Bag:       {self.path}",
            f"Messages:  {self.message_count}",
            f"Duration:  {self.duration_s:.3f} s",
            f"Status:    {'TRUNCATED (' + self.truncation_error + '); complete chunks shown' if self.truncated else 'complete'}",
            "Topics:",
        ]
        width = max((len(t) for t in self.topics), default=0)
        for topic in sorted(self.topics):
            info = self.topics[topic]
            lines.append(f"  {topic:<{width}}  {info.count:>7}  {info.type_name}")
        return "\n".join(lines)


def bag_channels(reader: BagReader, topics: list[str] | None = None) -> dict[str, tuple[str, str]]:
    """{topic: (type name, offered QoS YAML)} of the topics that have messages: from the summary,
    else from one pass over the records (keeping no message)."""
    summary = reader.summary()
    if summary is not None and summary.statistics is not None:
        counts = summary.statistics.channel_message_counts
        return {ch.topic: (summary.schemas[ch.schema_id].name if ch.schema_id in summary.schemas else "",
                           ch.metadata.get("offered_qos_profiles", ""))
                for cid, ch in summary.channels.items() if counts.get(cid) and (not topics or ch.topic in topics)}
    found = {}
    for m in reader.messages(topics=topics or None):
        found.setdefault(m.topic, (m.type_name, m.qos_yaml))
    return found


def bag_info(path: str | Path, scan: bool = False) -> BagInfo:
    """Topics, counts and times of a bag: from the MCAP summary of a closed bag (instant, whatever
    its size), by reading every record of one without a summary (a recording cut short: then
    TRUNCATED with what the complete chunks hold), or by reading every record when ``scan``."""
    reader = BagReader(Path(path))
    summary = None if scan else reader.summary()
    if summary is not None and summary.statistics is not None:
        stats = summary.statistics
        topics = {}
        for cid, channel in summary.channels.items():
            count = stats.channel_message_counts.get(cid, 0)
            if count:
                schema = summary.schemas.get(channel.schema_id)
                topics[channel.topic] = TopicInfo(schema.name if schema else "", count)
        return BagInfo(reader.path, topics, stats.message_count, stats.message_start_time if stats.message_count else 0,
                       stats.message_end_time if stats.message_count else 0, False, "")
    topics: dict[str, TopicInfo] = {}
    start, end, count = None, None, 0
    for m in reader.messages():
        topics.setdefault(m.topic, TopicInfo(m.type_name)).count += 1
        start = m.log_time_ns if start is None else min(start, m.log_time_ns)
        end = m.log_time_ns if end is None else max(end, m.log_time_ns)
        count += 1
    return BagInfo(reader.path, topics, count, start or 0, end or 0, reader.truncated, reader.truncation_error)
