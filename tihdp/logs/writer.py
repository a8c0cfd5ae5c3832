"""``McapLogWriter``: rsl-rl's logging backend writing the run to ``<log_dir>/train.mcap`` (no wandb, no tensorboard).

Select it in the runner's config; rsl-rl builds it as ``McapLogWriter(log_dir=log_dir, **options)``::

    train_cfg["logger"] = {"class_name": "tihdp.logs.writer:McapLogWriter"}  # options: see McapLogWriter

Layout of the file (JSON messages, one JSON Schema per channel, see :mod:`tihdp.logs.schemas`):

==========================  =====================================================================================
topic                       message
==========================  =====================================================================================
``/train/<tag>``            one per ``add_scalar`` call: ``{"iteration": int, "step": int, "value": float|null}``,
                            e.g. ``/train/Loss/surrogate``, ``/train/Perf/total_fps``, ``/train/Train/mean_reward``
``/config``                 once, from ``store_config``: ``{"iteration": null, "env_cfg": {...}, "train_cfg": {...}}``
``/checkpoints``            per ``save_model``: ``{"iteration": int, "path": str}``
``/files``                  per ``save_file``: ``{"iteration", "path", "size", "attachment"}``; the file's bytes are
                            an MCAP attachment named ``attachment`` when not larger than ``max_attachment_bytes``
==========================  =====================================================================================

One topic per tag, not per namespace: in Foxglove's Plot panel a series is a message path either way
(``/train/Loss/surrogate.value`` versus ``/train/Loss.surrogate``), but a per-tag message is complete the moment
``add_scalar`` returns. A per-namespace message would have to be held back until its iteration ends, which rsl-rl
never signals, so the last iteration before a crash would be lost, and its schema could not list the fields ahead
(episode extras appear when the first episode ends). Every scalar channel shares the schema ``tihdp.logs.Scalar``
and carries the original tag in its channel metadata (``tag``).

Time base: ``log_time`` = the recorder's clock (wall clock at start + monotonic elapsed, ns since the Unix epoch);
the x axis "timestamp" of a Plot therefore is wall time. Every scalar message also carries ``iteration``, the
training iteration, for an x axis by iteration (``/train/Loss/surrogate.iteration``). rsl-rl logs
``Train/mean_reward/time`` and ``Train/mean_episode_length/time`` with elapsed seconds as ``global_step``; such
tags (suffixes ``time_axis_suffixes``) keep that number in ``step`` and get the current iteration in ``iteration``.
On all other tags ``step == iteration``. Non-finite values are written as ``"value": null`` with
``"nonfinite": "nan" | "inf" | "-inf"`` (strict JSON); :func:`tihdp.logs.reader.read_scalars` restores them.

The metadata record ``tihdp`` holds the package version, the start time (ISO 8601 UTC and ns), the time base,
``kind: train`` and the log folder. If ``train.mcap`` already exists (a resumed run in the same folder), the new
file is ``train-1.mcap``, ``train-2.mcap``, ...: an old record is never overwritten. Flushing and crash safety are
those of :class:`tihdp.logs.recorder.McapRecorder`; a checkpoint also flushes.
"""

from __future__ import annotations

import math
import mimetypes
import os
from collections.abc import Sequence
from pathlib import Path

from rsl_rl.utils.log_writer import LogWriter

from tihdp.logs.jsonable import to_jsonable
from tihdp.logs.recorder import McapRecorder
from tihdp.logs.schemas import (
    CHECKPOINT_SCHEMA,
    CHECKPOINT_TOPIC,
    CONFIG_SCHEMA,
    CONFIG_TOPIC,
    FILE_SCHEMA,
    FILE_TOPIC,
    SCALAR_SCHEMA,
    TAG_METADATA_KEY,
    TRAIN_TOPIC_PREFIX,
)


def _free_path(path: Path) -> Path:
    """``path`` if it does not exist, else the first free ``<stem>-<n><suffix>`` beside it."""
    candidate, n = path, 0
    while candidate.exists():
        n += 1
        candidate = path.with_name(f"{path.stem}-{n}{path.suffix}")
    return candidate


def _nonfinite_name(value: float) -> str:
    """The ``nonfinite`` key of a non-finite float: ``"nan"``, ``"inf"`` or ``"-inf"``."""
    if math.isnan(value):
        return "nan"
    return "inf" if value > 0 else "-inf"


class McapLogWriter(LogWriter):
    """rsl-rl ``LogWriter`` recording scalars, configs and checkpoints in one MCAP file (see the module doc).

    Args:
        log_dir: the run's folder (given by rsl-rl); the file is ``<log_dir>/<file_name>``.
        file_name: name of the MCAP file.
        topic_prefix: scalars go on ``<topic_prefix>/<tag>``.
        chunk_size: uncompressed chunk size in bytes; at most this much is lost when the process is killed.
        compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
        flush_interval_s: pending messages reach the file at least this often (``None``: only when a chunk is
            full, on a checkpoint and on ``stop``).
        time_axis_suffixes: tags whose ``global_step`` is not the iteration (rsl-rl's ``.../time`` tags).
        max_attachment_bytes: files given to ``save_file`` up to this size are stored as attachments.
    """

    def __init__(
        self,
        log_dir: str | os.PathLike[str],
        file_name: str = "train.mcap",
        topic_prefix: str = TRAIN_TOPIC_PREFIX,
        chunk_size: int = 64 * 1024,
        compression: str = "zstd",
        flush_interval_s: float | None = 2.0,
        time_axis_suffixes: Sequence[str] = ("/time",),
        max_attachment_bytes: int = 4 * 2**20,
    ) -> None:
        self.log_dir = Path(log_dir)
        self.path = _free_path(self.log_dir / file_name)
        self.topic_prefix = "/" + topic_prefix.strip("/") if topic_prefix.strip("/") else ""
        self.time_axis_suffixes = tuple(time_axis_suffixes)
        self.max_attachment_bytes = int(max_attachment_bytes)
        self.recorder = McapRecorder(
            self.path,
            chunk_size=chunk_size,
            compression=compression,
            flush_interval_s=flush_interval_s,
            metadata={"kind": "train", "log_dir": str(self.log_dir), "writer": "tihdp.logs.writer:McapLogWriter"},
        )
        self.iteration: int | None = None
        """The last training iteration seen by ``add_scalar`` (``None`` before the first)."""
        self._tag_topics: dict[str, str] = {}
        self._topic_tags: dict[str, str] = {}

    def add_scalar(self, tag: str, scalar_value: float, global_step: int) -> None:
        """Write ``scalar_value`` (a float, int, numpy scalar or one-element tensor) on ``/train/<tag>``."""
        step = int(global_step)
        if tag.endswith(self.time_axis_suffixes):
            iteration = step if self.iteration is None else self.iteration
        else:
            iteration = self.iteration = step
        value = float(scalar_value)
        message: dict[str, object] = {"iteration": iteration, "step": step, "value": value}
        if not math.isfinite(value):
            message["value"] = None
            message["nonfinite"] = _nonfinite_name(value)
        self.recorder.write(self._scalar_topic(tag), message)

    def store_config(self, env_cfg: dict | object, train_cfg: dict) -> None:
        """Write both configurations, made JSON-safe, as one message on ``/config`` (non-dicts as ``{"repr": str}``)."""
        env = to_jsonable(env_cfg)
        train = to_jsonable(train_cfg)
        message = {
            "iteration": self.iteration,
            "env_cfg": env if isinstance(env, dict) else {"repr": str(env)},
            "train_cfg": train if isinstance(train, dict) else {"repr": str(train)},
        }
        self.recorder.register_topic(CONFIG_TOPIC, CONFIG_SCHEMA)
        self.recorder.write(CONFIG_TOPIC, message)

    def save_model(self, model_path: str, it: int) -> None:
        """Record the checkpoint's path and iteration on ``/checkpoints`` (the model stays on disk) and flush."""
        self.recorder.register_topic(CHECKPOINT_TOPIC, CHECKPOINT_SCHEMA)
        self.recorder.write(CHECKPOINT_TOPIC, {"iteration": int(it), "path": os.fspath(model_path)})
        self.recorder.flush()

    def save_file(self, path: str) -> None:
        """Record ``path`` on ``/files``; store its bytes as an attachment if it is small enough."""
        size = os.path.getsize(path)
        attachment = None
        if size <= self.max_attachment_bytes:
            attachment = self._attachment_name(Path(path))
            media_type = mimetypes.guess_type(attachment)[0] or "application/octet-stream"
            self.recorder.add_attachment(attachment, Path(path).read_bytes(), media_type=media_type)
        self.recorder.register_topic(FILE_TOPIC, FILE_SCHEMA)
        message = {"iteration": self.iteration, "path": os.fspath(path), "size": size, "attachment": attachment}
        self.recorder.write(FILE_TOPIC, message)

    def stop(self) -> None:
        """Finish the MCAP file (summary and indexes). Safe to call more than once."""
        self.recorder.close()

    def _scalar_topic(self, tag: str) -> str:
        """The topic of ``tag``, registered on first use; distinct tags never share a topic."""
        topic = self._tag_topics.get(tag)
        if topic is not None:
            return topic
        base = f"{self.topic_prefix}/{tag.strip('/')}"
        topic, n = base, 0
        while topic in self._topic_tags:
            n += 1
            topic = f"{base}~{n}"
        self.recorder.register_topic(topic, SCALAR_SCHEMA, metadata={TAG_METADATA_KEY: tag})
        self._tag_topics[tag] = topic
        self._topic_tags[topic] = tag
        return topic

    def _attachment_name(self, path: Path) -> str:
        """``path`` relative to the log folder when inside it (``git/rsl_rl.diff``), else its file name."""
        try:
            return path.resolve().relative_to(self.log_dir.resolve()).as_posix()
        except ValueError:
            return path.name

    def __repr__(self) -> str:
        return f"McapLogWriter({str(self.path)!r}, iteration={self.iteration})"

