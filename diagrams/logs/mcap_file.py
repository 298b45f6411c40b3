"""An MCAP file that is never left half-written, and the repair of one that was cut short.

Messages are Protobuf Foxglove schemas (schema names `foxglove.*`) or JSON with a JSON
schema; chunks are zstd-compressed. A file is written as `NAME.mcap.partial` and renamed
to `NAME.mcap` when closed; an exception, SIGTERM or normal interpreter exit still closes
it, and a file cut short (SIGKILL, power loss) is repaired by `scripts/mcap_recover.py`,
losing at most the chunk that was being written.
"""

from __future__ import annotations

import atexit
import json
import os
import signal
import threading
import weakref
from pathlib import Path

from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

import diagrams


class LoggingError(ValueError):
    """A logger that cannot be set up; raised before any simulation starts."""


class McapFile:
    """An MCAP file being written: `<path>.partial` until `close()` renames it to `<path>`.

    `flush()` finishes the current chunk and hands it to the OS, so that a killed process
    loses at most what came after the last flush (or the last full chunk)."""

    def __init__(self, path: str | Path, chunk_size: int = 1 << 20, compression: str = "zstd"):
        self.path = Path(path)
        if self.path.suffix != ".mcap":
            raise LoggingError(f"an MCAP log path must end in .mcap, not {str(self.path)!r}")
        self.partial_path = self.path.with_name(self.path.name + ".partial")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._stream = open(self.partial_path, "wb")  # noqa: SIM115 (closed in close())
        except OSError as error:
            raise LoggingError(f"cannot write the log {str(self.path)!r}: {error}") from error
        compressions = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}
        if compression not in compressions:
            raise LoggingError(f"compression must be zstd or lz4, not {compression!r}")
        self._writer = Writer(
            self._stream, chunk_size=chunk_size, compression=compressions[compression]
        )
        self._writer.start(profile="", library=f"structdyn {diagrams.__version__}")
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, int] = {}
        self._lock = threading.Lock()
        self.closed = False
        _OPEN_FILES.add(self)
        _install_exit_handlers()

    @property
    def topics(self) -> list[str]:
        return list(self._topics)

    def protobuf_channel(self, topic: str, message_class) -> int:
        """Registers `topic` carrying `message_class` (its full name is the schema name)."""
        name = message_class.DESCRIPTOR.full_name
        if name not in self._schemas:
            descriptor = build_file_descriptor_set(message_class).SerializeToString()
            self._schemas[name] = self._writer.register_schema(name, "protobuf", descriptor)
        return self._channel(topic, self._schemas[name], "protobuf")

    def json_channel(self, topic: str, schema: dict) -> int:
        """Registers `topic` carrying JSON messages described by the JSON `schema`."""
        name = schema.get("title", topic)
        if name not in self._schemas:
            self._schemas[name] = self._writer.register_schema(
                name, "jsonschema", json.dumps(schema).encode()
            )
        return self._channel(topic, self._schemas[name], "json")

    def _channel(self, topic: str, schema_id: int, encoding: str) -> int:
        if topic in self._topics:
            raise LoggingError(f"topic {topic!r} is logged twice")
        self._topics[topic] = self._writer.register_channel(topic, encoding, schema_id)
        return self._topics[topic]

    def write(self, channel: int, log_time_ns: int, data: bytes) -> None:
        with self._lock:
            self._writer.add_message(channel, log_time_ns, data, log_time_ns)
            # The writer holds messages until a chunk is full; when it has just written
            # one, hand it to the OS at once so that it survives a SIGKILL (otherwise the
            # file buffer is empty and this costs nothing).
            self._stream.flush()

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        with self._lock:
            self._writer.add_metadata(name, {k: str(v) for k, v in values.items()})

    def flush(self) -> None:
        with self._lock:
            self._writer.flush()

    def close(self) -> Path:
        """Finishes the file (summary and footer) and renames it to its final name."""
        with self._lock:
            if self.closed:
                return self.path
            self.closed = True
            self._writer.finish()
            self._stream.close()
            os.replace(self.partial_path, self.path)
        _OPEN_FILES.discard(self)
        return self.path

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


_OPEN_FILES: weakref.WeakSet[McapFile] = weakref.WeakSet()


_HANDLERS_INSTALLED = False


def close_open_logs() -> None:
    """Closes every MCAP file still open (at exit, on SIGTERM)."""
    for log in list(_OPEN_FILES):
        log.close()


def _install_exit_handlers() -> None:
    global _HANDLERS_INSTALLED
    if _HANDLERS_INSTALLED:
        return
    _HANDLERS_INSTALLED = True
    atexit.register(close_open_logs)
    if threading.current_thread() is not threading.main_thread():
        return
    previous = signal.getsignal(signal.SIGTERM)

    def on_sigterm(signum, frame):
        close_open_logs()
        if callable(previous):
            previous(signum, frame)
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, on_sigterm)


def recover_log(source: str | Path, target: str | Path) -> dict[str, int]:
    """Rewrites a cut-short MCAP file (no summary or footer, e.g. a `.partial` left by a
    killed process) into a valid, indexed one, keeping every record up to the first
    incomplete or corrupt one (so at most the chunk being written is lost). Returns the
    counts of recovered messages, channels and metadata records."""
    from mcap.records import Channel, Chunk, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk

    source, target = Path(source), Path(target)
    if source.resolve() == target.resolve():
        raise LoggingError("recover into a new file, not over the damaged one")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    metadata: list[Metadata] = []

    def take(record):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            messages.append(record)
        elif isinstance(record, Metadata):
            metadata.append(record)

    with open(source, "rb") as stream:
        reader = StreamReader(stream, emit_chunks=True)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    for inner in breakup_chunk(record, validate_crc=True):
                        take(inner)
                else:
                    take(record)
        except Exception:  # the cut: a truncated or corrupt record ends the readable part
            pass
    with open(target, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="", library=f"structdyn {diagrams.__version__} (recovered)")
        schema_ids = {
            i: writer.register_schema(s.name, s.encoding, s.data) for i, s in schemas.items()
        }
        channel_ids = {
            i: writer.register_channel(
                c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata
            )
            for i, c in channels.items()
        }
        kept = 0
        for message in messages:
            if message.channel_id in channel_ids:
                writer.add_message(
                    channel_ids[message.channel_id],
                    message.log_time,
                    message.data,
                    message.publish_time,
                    message.sequence,
                )
                kept += 1
        for record in metadata:
            writer.add_metadata(record.name, record.metadata)
        writer.finish()
    return {"messages": kept, "channels": len(channel_ids), "metadata": len(metadata)}
