"""Read the controller's MCAP logs (``mcap-log`` crate) into numpy arrays.

Pure Python (the ``mcap`` PyPI package and numpy; no Rust extension needed)::

    from cassie_control import logs
    data = logs.read("run.mcap")           # {topic: {field: np.ndarray}}
    tick = data["/controller/tick"]
    tick["log_time"]                       # (n,) seconds
    tick["q"]                              # (n, 32): a JSON array per message, stacked
    tick["feet"]                           # (n, 4, 3): nested arrays become more dimensions

Files left by a killed process (no summary, no footer, possibly a cut last record) read up to
the last complete record: the reader is linear and stops quietly at a damaged tail (set
``strict=True`` to raise instead). JSON ``null`` (how the logger writes NaN and ±inf) becomes
NaN in float arrays. Nested objects flatten to dotted names (``{"a": {"b": 1}}`` → ``"a.b"``).
"""

from __future__ import annotations

import json
import os
from typing import Iterable, Iterator, Optional, Union

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader

__all__ = ["read", "topics", "LogReadError"]

PathLike = Union[str, "os.PathLike[str]"]


class LogReadError(ValueError):
    """A log could not be read: not MCAP, or a message that is not JSON."""


def _iter_records(stream, strict: bool) -> Iterator[tuple]:
    """Yields (channel, message) linearly, stopping at a truncated or damaged tail."""
    reader = NonSeekingReader(stream)
    it = reader.iter_messages(log_time_order=False)
    while True:
        try:
            _schema, channel, message = next(it)
        except StopIteration:
            return
        except (McapError, EOFError, ValueError, OSError) as e:  # cut file: keep the prefix
            if strict:
                raise LogReadError(f"damaged MCAP record: {e}") from e
            return
        yield channel, message


def topics(path: PathLike) -> list[str]:
    """Topics of the log's channels, in the order the channels appear (sorted by first use)."""
    from mcap.records import Channel
    from mcap.stream_reader import StreamReader

    seen: dict[str, None] = {}
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Channel):
                    seen.setdefault(record.topic, None)
        except (McapError, EOFError, ValueError, OSError):
            pass  # a cut file: the channels seen so far
    return list(seen)


def _flatten(obj: dict, prefix: str, out: dict) -> None:
    for key, value in obj.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            _flatten(value, name + ".", out)
        else:
            out[name] = value


def _stack(values: list) -> np.ndarray:
    """Stacks one field's values across messages (None → NaN for numbers)."""
    try:
        arr = np.asarray(values)
    except ValueError:  # ragged arrays
        arr = np.empty(len(values), dtype=object)
        arr[:] = [np.asarray(v) for v in values]
        return arr
    if arr.dtype == object:
        try:
            arr = np.asarray(values, dtype=np.float64)  # numbers with nulls
        except (TypeError, ValueError):
            pass
    return arr


def read(
    path: PathLike,
    topics: Optional[Iterable[str]] = None,  # noqa: F811 (shadows the function on purpose)
    strict: bool = False,
) -> dict[str, dict[str, np.ndarray]]:
    """Reads a log into ``{topic: {field: array}}``, each field stacked across messages.

    Each topic also gets ``log_time`` (float64 seconds), ``log_time_ns`` (int64) and
    ``sequence`` (int64; gaps mark records the logger dropped); messages are sorted by log time
    (stable). A record field with one of those names is overwritten; don't use them.

    :param topics: only these topics (default all).
    :param strict: raise :class:`LogReadError` on a damaged tail instead of returning the prefix.
    """
    wanted = None if topics is None else set(topics)
    per_topic: dict[str, dict] = {}
    with open(path, "rb") as f:
        for channel, message in _iter_records(f, strict):
            if wanted is not None and channel.topic not in wanted:
                continue
            if channel.message_encoding != "json":
                continue  # not one of ours
            try:
                obj = json.loads(message.data)
            except ValueError as e:
                raise LogReadError(f"{channel.topic}: message {message.sequence} is not JSON: {e}") from e
            flat: dict = {}
            if isinstance(obj, dict):
                _flatten(obj, "", flat)
            else:
                flat["value"] = obj
            acc = per_topic.setdefault(channel.topic, {"rows": [], "t": [], "seq": []})
            acc["rows"].append(flat)
            acc["t"].append(message.log_time)
            acc["seq"].append(message.sequence)

    result: dict[str, dict[str, np.ndarray]] = {}
    for topic, acc in per_topic.items():
        t_ns = np.asarray(acc["t"], dtype=np.int64)
        order = np.argsort(t_ns, kind="stable")
        rows = [acc["rows"][i] for i in order]
        names: dict[str, None] = {}
        for row in rows:
            names.update(dict.fromkeys(row))
        fields = {name: _stack([row.get(name) for row in rows]) for name in names}
        fields["log_time_ns"] = t_ns[order]
        fields["log_time"] = t_ns[order] * 1e-9
        fields["sequence"] = np.asarray(acc["seq"], dtype=np.int64)[order]
        result[topic] = fields
    return result
