"""Writing a run's bag: a rosbag2-style folder with one chunked MCAP file.

Messages are buffered into zstd chunks; a chunk is written when it is full and at least
every ``flush()`` call (the recorder flushes once a second), so a recording killed with
SIGKILL keeps everything up to its last complete chunk. ``close()`` writes the MCAP
summary and ``metadata.yaml`` (rosbag2 format version 8).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer

from lgrhp_bags.msgdefs import full_definition, normalize_type

ROSBAG2_VERSION = 8


@dataclass
class _Topic:
    channel_id: int
    type_name: str
    qos_yaml: str
    count: int = 0


class BagWriter:
    """``BagWriter(folder)`` creates ``folder/`` and ``folder/<name>_0.mcap``.

    ``add_topic(topic, type_name, qos_yaml)`` once per topic, then ``write(topic, cdr_bytes,
    log_time_ns)``; ``flush()`` to make the data so far survive a crash; ``close()``.
    """

    def __init__(self, folder: str | Path, chunk_size_bytes: int = 256 * 1024) -> None:
        self.folder = Path(folder)
        if self.folder.exists() and any(self.folder.iterdir()):
            raise FileExistsError(f"bag folder {self.folder} exists and is not empty")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.folder / f"{self.folder.name}_0.mcap"
        self._stream = open(self.mcap_path, "wb")
        self._writer = Writer(self._stream, chunk_size=chunk_size_bytes, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="lgrhp_bags")
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        self._closed = False

    @property
    def topics(self) -> dict[str, str]:
        return {t: v.type_name for t, v in self._topics.items()}

    def has_topic(self, topic: str) -> bool:
        return topic in self._topics

    def add_topic(self, topic: str, type_name: str, qos_yaml: str = "", definition: str | None = None) -> None:
        """Register a topic; its schema is the full concatenated ros2msg definition."""
        type_name = normalize_type(type_name)
        if type_name not in self._schemas:
            text = definition if definition is not None else full_definition(type_name)
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=text.encode())
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": qos_yaml})
        self._topics[topic] = _Topic(channel_id, type_name, qos_yaml)

    def write(self, topic: str, data: bytes, log_time_ns: int | None = None, publish_time_ns: int | None = None) -> None:
        t = self._topics[topic]
        now = time.time_ns() if log_time_ns is None else int(log_time_ns)
        self._writer.add_message(channel_id=t.channel_id, log_time=now, data=bytes(data),
                                 publish_time=now if publish_time_ns is None else int(publish_time_ns),
                                 sequence=t.count)
        t.count += 1
        self._first_ns = now if self._first_ns is None else min(self._first_ns, now)
        self._last_ns = now if self._last_ns is None else max(self._last_ns, now)

    def flush(self) -> None:
        """Write the chunk in progress and flush the file."""
        if not self._closed:
            self._writer.flush()

    def close(self) -> Path:
        """Finish the MCAP file and write metadata.yaml; returns the bag folder."""
        if self._closed:
            return self.folder
        self._closed = True
        self._writer.finish()
        self._stream.close()
        self._write_metadata()
        return self.folder

    def _write_metadata(self) -> None:
        count = sum(t.count for t in self._topics.values())
        start = self._first_ns or 0
        duration = (self._last_ns - self._first_ns) if count else 0
        info = {
            "rosbag2_bagfile_information": {
                "version": ROSBAG2_VERSION,
                "storage_identifier": "mcap",
                "duration": {"nanoseconds": duration},
                "starting_time": {"nanoseconds_since_epoch": start},
                "message_count": count,
                "topics_with_message_count": [
                    {
                        "topic_metadata": {
                            "name": topic,
                            "type": t.type_name,
                            "serialization_format": "cdr",
                            "offered_qos_profiles": t.qos_yaml,
                            "type_description_hash": "",
                        },
                        "message_count": t.count,
                    }
                    for topic, t in self._topics.items()
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [self.mcap_path.name],
                "files": [{
                    "path": self.mcap_path.name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }],
                "custom_data": {"recorder": "lgrhp_bags"},
                "ros_distro": "jazzy",
            }
        }
        (self.folder / "metadata.yaml").write_text(yaml.safe_dump(info, sort_keys=False))
