"""``python -m tihdp.logs.info FILE.mcap``: what ``mcap info`` prints, from the mcap Python library.

The mcap CLI is a Go program that no package registry reachable here ships, so this module prints the same
summary (library, message count, duration, start / end, compression per chunk type, one line per channel with its
message count, rate, schema name and schema encoding, counts of channels, attachments and metadata). A finished
file is summarised from its summary section, as ``mcap info`` does; a file whose writer was killed (no summary)
is read front to back up to its last complete chunk, and the output says so (the mcap CLI reads such a file only
after ``mcap recover``).
"""

from __future__ import annotations

import argparse
import datetime
import os
import sys
from collections import Counter
from dataclasses import dataclass, field

from mcap.records import Attachment, Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from tihdp.logs.reader import _TRUNCATION_ERRORS, _linear_records, _seeking_reader


@dataclass
class McapSummary:
    """The numbers ``mcap info`` shows. Times in ns since the Unix epoch; sizes in bytes."""

    library: str = ""
    profile: str = ""
    finished: bool = True
    messages: int = 0
    start_ns: int = 0
    end_ns: int = 0
    chunks: Counter = field(default_factory=Counter)
    compressed: Counter = field(default_factory=Counter)
    uncompressed: Counter = field(default_factory=Counter)
    channels: list[tuple[int, str, int, str, str]] = field(default_factory=list)
    """(id, topic, messages, schema name, schema encoding) per channel."""
    attachments: int = 0
    metadata: int = 0


def summarize(path: str | os.PathLike[str]) -> McapSummary:
    """Summary of an MCAP file, finished (from its summary section) or truncated (read linearly)."""
    out = McapSummary()
    with open(path, "rb") as f:
        reader = _seeking_reader(f)
        if reader is not None:
            header, summary = reader.get_header(), reader.get_summary()
            out.library, out.profile = header.library, header.profile
            stats = summary.statistics
            out.messages = stats.message_count
            out.start_ns, out.end_ns = stats.message_start_time, stats.message_end_time
            out.attachments, out.metadata = stats.attachment_count, stats.metadata_count
            for index in summary.chunk_indexes:
                out.chunks[index.compression] += 1
                out.compressed[index.compression] += index.compressed_size
                out.uncompressed[index.compression] += index.uncompressed_size
            for cid, ch in sorted(summary.channels.items()):
                schema = summary.schemas.get(ch.schema_id)
                out.channels.append((cid, ch.topic, stats.channel_message_counts.get(cid, 0),
                                     schema.name if schema else "", schema.encoding if schema else ""))
            return out
        return _linear(f, out)


def _linear(f, out: McapSummary) -> McapSummary:
    """Count records front to back (a file without summary); stops where the bytes end."""
    out.finished = False
    f.seek(0)
    try:
        for record in StreamReader(f, emit_chunks=True).records:
            if isinstance(record, Header):
                out.library, out.profile = record.library, record.profile
            elif isinstance(record, Chunk):
                out.chunks[record.compression] += 1
                out.compressed[record.compression] += len(record.data)
                out.uncompressed[record.compression] += record.uncompressed_size
            elif isinstance(record, Attachment):
                out.attachments += 1
            elif isinstance(record, Metadata):
                out.metadata += 1
    except _TRUNCATION_ERRORS:
        pass
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    counts: Counter = Counter()
    times: list[int] = []
    for record in _linear_records(f, schemas, channels):
        if isinstance(record, Message):
            counts[record.channel_id] += 1
            times.append(record.log_time)
    out.messages = sum(counts.values())
    out.start_ns, out.end_ns = (min(times), max(times)) if times else (0, 0)
    for cid, ch in sorted(channels.items()):
        schema = schemas.get(ch.schema_id)
        out.channels.append((cid, ch.topic, counts[cid], schema.name if schema else "", schema.encoding if schema
                             else ""))
    return out


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.2f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.2f} GiB"


def _stamp(ns: int) -> str:
    iso = datetime.datetime.fromtimestamp(ns // 1_000_000_000, tz=datetime.UTC).strftime("%Y-%m-%dT%H:%M:%S")
    return f"{iso}.{ns % 1_000_000_000:09d}Z ({ns // 1_000_000_000}.{ns % 1_000_000_000:09d})"


def format_summary(s: McapSummary) -> str:
    """The summary in ``mcap info``'s layout."""
    duration = (s.end_ns - s.start_ns) / 1e9
    lines = [f"library:   {s.library}", f"profile:   {s.profile}", f"messages:  {s.messages}",
             f"duration:  {duration:.6f}s", f"start:     {_stamp(s.start_ns)}", f"end:       {_stamp(s.end_ns)}"]
    if not s.finished:
        lines.insert(0, "note:      no summary section (writer did not finish); read front to back up to the last "
                        "complete chunk")
    lines.append("compression:")
    for kind in sorted(s.chunks):
        comp, unc = s.compressed[kind], s.uncompressed[kind]
        ratio = 100.0 * (1 - comp / unc) if unc else 0.0
        rate = _size(unc / duration) + "/sec" if duration > 0 else "-"
        lines.append(f"\t{kind or 'none'}: [{s.chunks[kind]}/{sum(s.chunks.values())} chunks] "
                     f"[{_size(unc)}/{_size(comp)} ({ratio:.2f}%)] [{rate}]")
    lines.append("channels:")
    width = max((len(topic) for _, topic, *_ in s.channels), default=0)
    for cid, topic, count, schema, encoding in s.channels:
        hz = f"{count / duration:.2f} Hz" if duration > 0 else "-"
        lines.append(f"\t({cid}) {topic.ljust(width)}  {count:>6} msgs ({hz}) : {schema} [{encoding}]")
    lines += [f"channels: {len(s.channels)}", f"attachments: {s.attachments}", f"metadata: {s.metadata}"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Print the summary of each file; ``error: file: ...`` and exit 2 for a missing or non-MCAP file."""
    parser = argparse.ArgumentParser(prog="python -m tihdp.logs.info", description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+", help=".mcap files")
    args = parser.parse_args(argv)
    for k, path in enumerate(args.files):
        if not os.path.isfile(path):
            print(f"error: file: no such file: {path}", file=sys.stderr)
            return 2
        with open(path, "rb") as f:
            if f.read(8) != b"\x89MCAP0\r\n":
                print(f"error: file: not an MCAP file (bad magic): {path}", file=sys.stderr)
                return 2
        if len(args.files) > 1:
            print(("\n" if k else "") + f"{path}:")
        print(format_summary(summarize(path)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
