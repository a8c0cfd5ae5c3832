"""``McapRecorder``: JSON messages on named topics, each with a JSON Schema, into one chunked, indexed MCAP file.

The general writer behind the training log (:class:`tihdp.logs.writer.McapLogWriter`) and the evaluation episode
logs. Usage::

    with McapRecorder("run/eval.mcap", metadata={"kind": "eval"}) as rec:
        rec.register_topic("/robots", {"type": "object", "properties": {"step": {"type": "integer"}}})
        rec.write("/robots", {"step": 0, "pose": [0.0, 0.0, 0.0]})

Time base: ``log_time`` (and ``publish_time``) of a message is nanoseconds since the Unix epoch, taken as the wall
clock at the recorder's start plus the monotonic time elapsed since: it never jumps backwards (NTP, DST) and is
still readable as a date. :meth:`McapRecorder.now_ns` gives it; ``write(..., log_time_ns=...)`` overrides it.

Crash safety: messages are grouped into compressed chunks of about ``chunk_size`` bytes. A chunk reaches the file
when it is full, on :meth:`McapRecorder.flush`, and, with ``flush_interval_s`` set, from a background thread at
most that many seconds after a message was written. A process killed with SIGKILL therefore loses at most the last
``flush_interval_s`` seconds; :func:`tihdp.logs.reader.read_messages` reads such a file (no summary, no footer) up
to its last complete chunk. :meth:`McapRecorder.close` writes the summary section (schemas, channels, statistics,
chunk / metadata / attachment indexes) and the footer. It runs at most once: on ``close()``, when the recorder is
garbage-collected, or at interpreter exit, whichever comes first; a forked child never closes its parent's file.

Schemas are checked against what Foxglove can load (:func:`tihdp.logs.foxglove.foxglove_schema_problems`: one
``type`` per property, no ``null`` type, no arrays of arrays); pass ``foxglove_schemas=False`` to skip that.
Messages are not validated against their schema; they are made JSON-safe by :func:`tihdp.logs.jsonable.to_jsonable`
(non-finite floats become ``null``).
"""

from __future__ import annotations

import datetime
import json
import os
import threading
import time
import weakref
from collections.abc import Mapping
from pathlib import Path
from typing import Any, BinaryIO

from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from tihdp.logs.foxglove import foxglove_schema_problems
from tihdp.logs.jsonable import to_jsonable
from tihdp.logs.schemas import METADATA_NAME

_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


def _encode(obj: Any) -> bytes:
    """Compact strict JSON (no NaN / Infinity tokens) of ``to_jsonable(obj)``, UTF-8."""
    return json.dumps(to_jsonable(obj), allow_nan=False, separators=(",", ":"), ensure_ascii=False).encode()


class _Sink:
    """The open file and its mcap writer, shared by a recorder, its flush thread and its finalizer.

    Holds no reference to the recorder, so that the recorder can be garbage-collected while the thread runs.
    """

    def __init__(self, stream: BinaryIO, writer: Writer) -> None:
        self.stream = stream
        self.writer = writer
        self.lock = threading.Lock()
        self.stopped = threading.Event()
        self.closed = False
        self.dirty = False
        self.pid = os.getpid()

    def flush(self) -> None:
        """Write the chunk in progress and flush the OS-level buffer, if anything was written since the last flush."""
        with self.lock:
            if self.closed or not self.dirty or os.getpid() != self.pid:
                return
            self.writer.flush()
            self.dirty = False

    def close(self) -> None:
        """Write the summary section and footer, then close the file. Idempotent; a no-op in a forked child."""
        self.stopped.set()
        with self.lock:
            if self.closed:
                return
            self.closed = True
            if os.getpid() != self.pid:
                return
            try:
                self.writer.finish()
            finally:
                self.stream.close()


def _flush_loop(sink: _Sink, interval_s: float) -> None:
    """Body of the flush thread: flush every ``interval_s`` until the sink closes."""
    while not sink.stopped.wait(interval_s):
        sink.flush()


class McapRecorder:
    """Writes JSON messages on named topics, each topic with a JSON Schema, into one MCAP file (see module doc).

    Args:
        path: the ``.mcap`` file to create; missing parent folders are created.
        chunk_size: target uncompressed chunk size in bytes (mcap's default is 1 MiB; small chunks lose less).
        compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
        flush_interval_s: flush from a background thread at least this often while data is pending; ``None``: no
            thread, chunks reach the file only when full, on :meth:`flush` and on :meth:`close`.
        metadata: extra entries of the ``tihdp`` metadata record (which always holds the package version, the
            start time and the time base).
        overwrite: replace an existing file instead of raising :class:`FileExistsError`.
        foxglove_schemas: reject (ValueError) topic schemas that Foxglove could not load.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        chunk_size: int = 64 * 1024,
        compression: str = "zstd",
        flush_interval_s: float | None = 2.0,
        metadata: Mapping[str, str] | None = None,
        overwrite: bool = False,
        foxglove_schemas: bool = True,
    ) -> None:
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}, got {compression!r}")
        if chunk_size <= 0:
            raise ValueError(f"chunk_size must be positive, got {chunk_size}")
        if flush_interval_s is not None and flush_interval_s <= 0:
            raise ValueError(f"flush_interval_s must be positive or None, got {flush_interval_s}")
        self.path = Path(path)
        self.foxglove_schemas = foxglove_schemas
        self.path.parent.mkdir(parents=True, exist_ok=True)
        stream = open(self.path, "wb" if overwrite else "xb")  # closed by the sink
        self.start_time_ns = time.time_ns()
        self._start_monotonic_ns = time.monotonic_ns()
        try:
            writer = Writer(stream, chunk_size=chunk_size, compression=_COMPRESSION[compression])
            writer.start(library=f"tihdp.logs/{_package_version()}")
        except BaseException:
            stream.close()
            raise
        self._sink = _Sink(stream, writer)
        self._finalizer = weakref.finalize(self, self._sink.close)
        self._schemas: dict[tuple[str, bytes], int] = {}
        self._channels: dict[str, tuple[int, bytes]] = {}
        self._sequence: dict[int, int] = {}
        start = datetime.datetime.fromtimestamp(self.start_time_ns / 1e9, tz=datetime.UTC)
        self.add_metadata(
            METADATA_NAME,
            {
                "version": _package_version(),
                "start_time": start.isoformat(),
                "start_time_ns": str(self.start_time_ns),
                "time_base": "log_time = ns since Unix epoch: wall clock at start + monotonic time elapsed",
                **dict(metadata or {}),
            },
        )
        self._thread: threading.Thread | None = None
        if flush_interval_s is not None:
            self._thread = threading.Thread(
                target=_flush_loop, args=(self._sink, flush_interval_s), name=f"McapRecorder-flush:{self.path.name}",
                daemon=True,
            )
            self._thread.start()

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run (explicitly, by garbage collection or at exit)."""
        return self._sink.closed

    @property
    def topics(self) -> tuple[str, ...]:
        """The registered topics, in registration order."""
        return tuple(self._channels)

    def now_ns(self) -> int:
        """The recorder's clock: ns since the Unix epoch, monotonic (start wall clock + monotonic elapsed)."""
        return self.start_time_ns + (time.monotonic_ns() - self._start_monotonic_ns)

    def register_topic(
        self,
        topic: str,
        schema: Mapping[str, Any],
        *,
        schema_name: str | None = None,
        metadata: Mapping[str, str] | None = None,
    ) -> None:
        """Declare ``topic`` with a JSON Schema (one schema record is shared by topics with equal schemas).

        Registering a topic again with the same schema is a no-op; with a different schema it raises ValueError,
        as does a schema Foxglove could not load (unless ``foxglove_schemas=False``). ``schema_name`` defaults to
        the schema's ``title``, else the topic. ``metadata`` goes on the channel.
        """
        if self.foxglove_schemas and (problems := foxglove_schema_problems(schema)):
            raise ValueError(f"schema of {topic!r} would not load in Foxglove: " + "; ".join(problems))
        name = schema_name or str(schema.get("title") or topic)
        data = json.dumps(to_jsonable(schema), allow_nan=False, sort_keys=True).encode()
        with self._sink.lock:
            self._check_open()
            if topic in self._channels:
                if self._channels[topic][1] != data:
                    raise ValueError(f"topic {topic!r} is already registered with a different schema")
                return
            schema_id = self._schemas.get((name, data))
            if schema_id is None:
                schema_id = self._sink.writer.register_schema(name, SchemaEncoding.JSONSchema, data)
                self._schemas[(name, data)] = schema_id
            channel_id = self._sink.writer.register_channel(
                topic, MessageEncoding.JSON, schema_id, metadata=dict(metadata or {})
            )
            self._channels[topic] = (channel_id, data)

    def write(self, topic: str, message: Mapping[str, Any], *, log_time_ns: int | None = None) -> int:
        """Write one JSON message on a registered topic; returns its log time in ns (default: :meth:`now_ns`)."""
        if topic not in self._channels:
            raise KeyError(f"topic {topic!r} is not registered; call register_topic first")
        channel_id = self._channels[topic][0]
        data = _encode(message)
        log_time = self.now_ns() if log_time_ns is None else int(log_time_ns)
        with self._sink.lock:
            self._check_open()
            sequence = self._sequence.get(channel_id, 0)
            self._sequence[channel_id] = (sequence + 1) % 2**32
            self._sink.writer.add_message(channel_id, log_time, data, log_time, sequence)
            self._sink.dirty = True
        return log_time

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP metadata record (string keys and values; other values are converted with ``str``)."""
        with self._sink.lock:
            self._check_open()
            self._sink.writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})
            self._sink.dirty = True

    def add_attachment(
        self, name: str, data: bytes, *, media_type: str = "application/octet-stream", log_time_ns: int | None = None
    ) -> None:
        """Write an MCAP attachment (a named blob, e.g. a git diff) at ``log_time_ns`` (default: now)."""
        log_time = self.now_ns() if log_time_ns is None else int(log_time_ns)
        with self._sink.lock:
            self._check_open()
            self._sink.writer.add_attachment(log_time, log_time, name, media_type, bytes(data))
            self._sink.dirty = True

    def flush(self) -> None:
        """Write the chunk in progress to the file now (no fsync). A no-op once closed."""
        self._sink.flush()

    def close(self) -> None:
        """Finish the file (summary, indexes, footer) and stop the flush thread. Safe to call more than once."""
        self._finalizer()
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join()

    def _check_open(self) -> None:
        """Raise RuntimeError once the recorder is closed."""
        if self._sink.closed:
            raise RuntimeError(f"McapRecorder for {self.path} is closed")

    def __enter__(self) -> McapRecorder:
        """Use as a context manager: the file is finished on leaving the block."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Finish the file (see :meth:`close`)."""
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self.closed else "open"
        return f"McapRecorder({str(self.path)!r}, {state}, topics={len(self._channels)})"


def _package_version() -> str:
    """tihdp's version string (``tihdp.__version__``)."""
    from tihdp import __version__

    return __version__
