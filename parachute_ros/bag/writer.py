"""Writing rosbag2 bags (mcap or sqlite3) with ``rosbags``.

A bag is a directory ``PATH`` holding ``PATH.mcap`` (or ``PATH.db3``) and ``metadata.yaml``
(rosbag2 metadata version 9, as ROS 2 Jazzy writes). MCAP files embed the message definitions
(schemas, ``ros2msg`` encoding), so Foxglove opens them without a ROS installation; chunks are
zstd-compressed (``compress=True``, MCAP only). The bag receive time of every message equals
its header stamp (the callers pass the stamp as the receive time).

``BagWriter(buffered=True)`` keeps the messages in memory and writes them sorted by time at
:meth:`BagWriter.close` (stable: equal stamps keep their insertion order), so series added topic
by topic end up interleaved as a recorder would have written them.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

from rosbags.interfaces import Qos
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2.errors import WriterError

from parachute_ros.bag.errors import BagError
from parachute_ros.bag.messages import reliable_qos, typestore

STORAGES = ("mcap", "sqlite3")


def prepare_output(path: str | Path, *, force: bool) -> Path:
    """Refuse an existing output bag unless ``force`` (then remove it); create the parent."""
    p = Path(path)
    if p.exists() or p.is_symlink():
        if not force:
            raise BagError(f"output bag {str(p)!r} already exists; pass --force to overwrite it")
        if p.is_dir() and not p.is_symlink():
            if not (p / "metadata.yaml").exists() and any(p.iterdir()):
                raise BagError(f"output bag {str(p)!r} is a non-empty directory that is not a bag; "
                               "refusing to delete it even with --force")
            shutil.rmtree(p)
        else:
            p.unlink()
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:  # a parent that is a file, a read-only file system, ...
        raise BagError(f"output bag {str(p)!r}: cannot create {str(p.parent)!r} ({err.strerror or err})") from err
    return p


class BagWriter:
    """Context manager around :class:`rosbags.rosbag2.Writer`."""

    def __init__(self, path: str | Path, *, storage: str = "mcap", force: bool = False, compress: bool = True,
                 buffered: bool = True) -> None:
        if storage not in STORAGES:
            raise BagError(f"storage: must be one of {list(STORAGES)}, got {storage!r}")
        self.path = prepare_output(path, force=force)
        self.storage = storage
        self.buffered = buffered
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self._writer = Writer(self.path, version=9, storage_plugin=plugin)
        if compress and storage == "mcap":
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._connections: dict[str, Any] = {}
        self._types: dict[str, str] = {}
        self._pending: list[tuple[int, int, str, bytes]] = []
        self._open = False
        self.counts: dict[str, int] = {}

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def open(self) -> None:
        try:
            self._writer.open()
        except WriterError as err:
            raise BagError(f"cannot create bag {str(self.path)!r}: {err}") from err
        self._open = True

    def set_custom_data(self, key: str, value: str) -> None:
        """A string stored in metadata.yaml ``custom_data`` (and the MCAP metadata record)."""
        self._writer.set_custom_data(key, value)

    def add_topic(self, topic: str, msgtype: str, *, qos: Sequence[Qos] | None = None,
                  msgdef: str | None = None, rihs01: str | None = None) -> None:
        """Register ``topic``; ``msgdef``/``rihs01`` are needed only for types unknown to the typestore."""
        if topic in self._connections:
            if self._types[topic] != msgtype:
                raise BagError(f"bag {str(self.path)!r}: topic {topic!r} already has type {self._types[topic]!r}, "
                               f"cannot add it as {msgtype!r}")
            return
        if msgdef is None and msgtype not in typestore().types:
            raise BagError(f"bag {str(self.path)!r}: message type {msgtype!r} of topic {topic!r} is not in the "
                           "ROS 2 Jazzy typestore; its definition is needed to write it")
        kwargs: dict[str, Any] = {"offered_qos_profiles": list(qos) if qos is not None else [reliable_qos()]}
        if msgdef is not None and rihs01 is not None:
            kwargs.update(msgdef=msgdef, rihs01=rihs01)
        else:
            kwargs["typestore"] = typestore()
        self._connections[topic] = self._writer.add_connection(topic, msgtype, **kwargs)
        self._types[topic] = msgtype
        self.counts[topic] = 0

    def write(self, topic: str, stamp_ns: int, data: bytes | memoryview) -> None:
        """One serialized message, received at ``stamp_ns`` (ns since the epoch)."""
        if topic not in self._connections:
            raise BagError(f"bag {str(self.path)!r}: topic {topic!r} was not added before writing")
        if stamp_ns < 0:
            raise BagError(f"bag {str(self.path)!r}: negative time stamp {stamp_ns} ns on {topic!r}")
        self.counts[topic] += 1
        if self.buffered:
            self._pending.append((int(stamp_ns), len(self._pending), topic, bytes(data)))
        else:
            self._writer.write(self._connections[topic], int(stamp_ns), data)

    def write_many(self, topic: str, stamps_ns: Sequence[int], datas: Sequence[bytes]) -> None:
        if len(stamps_ns) != len(datas):
            raise BagError(f"write_many({topic!r}): {len(stamps_ns)} stamps for {len(datas)} messages")
        for ns, data in zip(stamps_ns, datas, strict=True):
            self.write(topic, int(ns), data)

    def close(self) -> None:
        if not self._open:
            return
        try:
            self._pending.sort(key=lambda item: (item[0], item[1]))
            for ns, _, topic, data in self._pending:
                self._writer.write(self._connections[topic], ns, data)
            self._pending.clear()
            self._writer.close()
        except (WriterError, OSError) as err:
            raise BagError(f"cannot write bag {str(self.path)!r}: {err}") from err
        finally:
            self._open = False

    def abort(self) -> None:
        """Close without finishing and delete the partial bag."""
        if self._open:
            self._writer.abort()
            self._open = False
        self._pending.clear()
        shutil.rmtree(self.path, ignore_errors=True)


def bag_size_bytes(path: str | Path) -> int:
    """Total size of the files of a bag directory (or of a single file)."""
    p = Path(path)
    if p.is_file():
        return p.stat().st_size
    return sum(f.stat().st_size for f in p.rglob("*") if f.is_file())
