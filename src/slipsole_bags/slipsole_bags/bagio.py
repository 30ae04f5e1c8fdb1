"""Reading and writing rosbag2 bags (mcap and sqlite3 storage), without ROS.

Reading (``BagReader``) takes a bag folder (metadata.yaml + storage files) or a single .mcap /
.db3 file, of metadata versions 1-9, and yields every message that is there as
``BagMessage(topic, type, msgdef, stamp_ns, data)`` in timestamp order:

- topics, types, QoS and definitions come from the storage files themselves (mcap channels
  and schemas, the sqlite3 topics and message_definitions tables), with metadata.yaml as a
  second source: a metadata.yaml whose QoS differs from the storage file's (as in rosbag2's
  own talker test bags) does not hide a single message;
- old-style type names (``pkg/Type``) are read as ``pkg/msg/Type``;
- definitions stored in the bag are registered for decoding; a type without a definition
  anywhere is reported by name, and the other topics are still read and decoded;
- damage is reported in ``problems`` (severity, text) and everything readable is read: a
  missing or unreadable metadata.yaml, a missing or unlisted storage file, a cut or corrupt
  mcap (chunk by chunk, salvaging a cut-off chunk) or db3 (page by page), an mcap without
  footer (writer killed), duplicate or out-of-order timestamps, requested topics that are
  not in the bag.

Writing (``BagWriter``) makes a version 9 bag as rosbag2 Jazzy does: metadata.yaml with each
topic's offered QoS (a YAML sequence) and type hash, storage files ``<name>_<i>.mcap`` or
``.db3`` holding the full message definitions and the QoS as a YAML string; optional splitting
by size or duration; never over an existing path. Data is handed to the OS at least every
``flush_period_s`` (mcap chunk closed / sqlite3 transaction committed), and metadata.yaml is
written when the bag is opened, on each new topic or file, and on close, so a killed writer
leaves a readable bag that lacks at most the last flush period.
"""

from __future__ import annotations

import heapq
import logging
import os
import re
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path, PurePath
from typing import NamedTuple, TypeAlias

import numpy as np
import yaml
from numba import njit

from . import qos as qosmod
from .columnar import Columns, Unsupported, decode_columns
from .mcap_io import McapFormatError, McapScan, McapWriter
from .sqlite_io import Sqlite3Scan, Sqlite3Writer
from .types import DefinitionError, TypeRegistry, normalize_type

log = logging.getLogger("slipsole_bags")

# one storage file being read: the two formats share problems, counts, out_of_order,
# duplicates, messages() and close(); the rest is told apart with isinstance
StorageScan: TypeAlias = McapScan | Sqlite3Scan

METADATA = "metadata.yaml"
STATE_KEY = "slipsole_bags.state"
_EXT = {"mcap": ".mcap", "sqlite3": ".db3"}
INT64_MAX = 9223372036854775807


class BagError(Exception):
    """A bag that cannot be read or written at all; the message says why."""


@dataclass
class Problem:
    severity: str  # 'error' (data lost or unreadable), 'warning', 'info'
    text: str

    def __str__(self):
        return f"{self.severity}: {self.text}"


class BagMessage(NamedTuple):
    topic: str
    type: str
    msgdef: str
    stamp_ns: int
    data: bytes


@dataclass
class Topic:
    name: str
    type: str  # normalized pkg/msg/Type
    stored_type: str = ""  # as written in the bag
    serialization_format: str = "cdr"
    qos: list = field(default_factory=list)  # offered_qos_profiles as read
    qos_metadata: list | None = None  # as metadata.yaml has them
    type_hash: str = ""
    msgdef: str = ""
    msgdef_encoding: str = ""
    message_count: int = 0  # counted in the storage files
    metadata_count: int | None = None

    @property
    def key(self):
        return (self.name, self.type)


@njit(cache=True)
def _gather_rows(buf, offsets, rows, cols, out):
    """out[rows[i], j] = buf[offsets[i] + cols[j]]: the wanted bytes of each payload."""
    for i in range(offsets.shape[0]):
        o = offsets[i]
        r = rows[i]
        for j in range(cols.shape[0]):
            out[r, j] = buf[o + cols[j]]


class RawColumn:
    """The raw CDR payloads of one topic, in the order ``messages`` yields them.

    Held as pieces (a uint8 buffer and offsets into it, one piece per chunk or file) so that
    no Python object is made per message: ``matrix`` gathers equal-length payloads into an
    (n, L) array with one numpy indexing per piece.
    """

    def __init__(self, topic: Topic, pieces: list):
        self.topic = topic
        self._bufs = [p[0] for p in pieces]
        if pieces:
            lt = np.concatenate([p[1] for p in pieces])
            piece = np.concatenate(
                [np.full(len(p[1]), k, dtype=np.int64) for k, p in enumerate(pieces)]
            )
            off = np.concatenate([p[2] for p in pieces])
            ln = np.concatenate([p[3] for p in pieces])
            order = np.argsort(lt, kind="stable")
            self.log_time, self._piece = lt[order], piece[order]
            self._off, self.length = off[order], ln[order]
        else:
            self.log_time = self._piece = self._off = self.length = np.zeros(0, np.int64)

    def __len__(self):
        return len(self.log_time)

    def payload(self, i: int) -> bytes:
        o = int(self._off[i])
        return self._bufs[self._piece[i]][o : o + int(self.length[i])].tobytes()

    def matrix(self, idx: np.ndarray, width: int, columns=None) -> np.ndarray:
        """Payloads ``idx`` (all ``width`` bytes long) as a (len(idx), width) uint8 array; or
        only their bytes at ``columns`` (sorted byte offsets), (len(idx), len(columns))."""
        cols = (
            np.arange(width, dtype=np.int64)
            if columns is None
            else np.asarray(columns, dtype=np.int64)
        )
        out = np.empty((len(idx), len(cols)), dtype=np.uint8)
        pieces = self._piece[idx]
        for k in np.unique(pieces):
            sel = np.flatnonzero(pieces == k)
            _gather_rows(self._bufs[k], self._off[idx[sel]], sel, cols, out)
        return out


def _same_topic(a: str, b: str) -> bool:
    return a == b or a.lstrip("/") == b.lstrip("/")


def _natural(path: Path):
    m = re.search(r"_(\d+)\.[^.]+(\.zstd)?$", path.name)
    return (int(m.group(1)) if m else -1, path.name)


class BagReader:
    """Read a rosbag2 bag robustly; see the module doc. Use as a context manager."""

    def __init__(self, path):
        self.path = Path(path)
        self.problems: list[Problem] = []
        self.metadata: dict | None = None
        self.version: int | None = None
        self.storage: str | None = None
        self.ros_distro: str | None = None
        self.compression_mode = ""
        self.files: list[Path] = []
        self.topics: dict[tuple, Topic] = {}
        self.registry = TypeRegistry()
        self._scans: list[tuple[Path, StorageScan, dict]] = []  # (file, scan, local id -> Topic)
        self._tmpdirs: list[str] = []
        self._reported: set = set()
        if not self.path.exists():
            raise BagError(f"bag {self.path} does not exist")
        try:
            self._open()
        except BaseException:
            self.close()
            raise

    # -- context
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        for _f, scan, _m in self._scans:
            try:
                scan.close()
            except Exception:  # noqa: BLE001
                pass
        self._scans = []
        for d in self._tmpdirs:
            shutil.rmtree(d, ignore_errors=True)
        self._tmpdirs = []

    def problem(self, severity: str, text: str):
        """Record (and log) a problem once."""
        if (severity, text) in self._reported:
            return
        self._reported.add((severity, text))
        self.problems.append(Problem(severity, text))
        getattr(log, {"error": "error", "warning": "warning"}.get(severity, "info"))(text)

    # -- opening
    def _open(self):
        if self.path.is_file():
            self.files = [self.path]
            self.storage = self._storage_of(self.path)
        else:
            self._read_metadata()
            self._find_files()
        for f in self.files:
            self._open_file(f)
        if not self._scans:
            raise BagError(
                f"bag {self.path}: no storage file could be read: "
                + "; ".join(p.text for p in self.problems if p.severity == "error")
            )
        self._merge_metadata()
        self._register_definitions()
        self._check()

    @staticmethod
    def _storage_of(path: Path) -> str | None:
        name = path.name[:-5] if path.name.endswith(".zstd") else path.name
        if name.endswith(".mcap"):
            return "mcap"
        if name.endswith(".db3"):
            return "sqlite3"
        return None

    def _read_metadata(self):
        mpath = self.path / METADATA
        if not mpath.exists():
            self.problem(
                "warning",
                f"{METADATA} is missing: reading the storage files found in "
                f"{self.path} (ros2 bag needs {METADATA}: `ros2 bag reindex` "
                f"rebuilds it)",
            )
            return
        try:
            doc = qosmod.safe_load(mpath.read_text())
            info = doc["rosbag2_bagfile_information"]
            if not isinstance(info, dict):
                raise TypeError("rosbag2_bagfile_information is not a mapping")
        except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
            self.problem(
                "error",
                f"{METADATA} cannot be read ({type(exc).__name__}: {exc}); "
                f"reading the storage files found in {self.path}",
            )
            return
        self.metadata = info
        self.version = info.get("version")
        self.storage = info.get("storage_identifier") or None
        self.ros_distro = info.get("ros_distro")
        self.compression_mode = (info.get("compression_mode") or "").lower()
        if self.compression_mode == "none":
            self.compression_mode = ""
        if isinstance(self.version, int) and self.version > 9:
            self.problem("warning", f"metadata version {self.version} is newer than 9; read as 9")
        fmt = info.get("compression_format") or ""
        if self.compression_mode and fmt != "zstd":
            self.problem("error", f"compression format {fmt!r} is not supported (zstd only)")
        custom = info.get("custom_data") or {}
        if isinstance(custom, dict) and custom.get(STATE_KEY) == "recording":
            self.problem(
                "warning",
                "the bag was not closed (recorder killed?): metadata.yaml "
                "is the one written while recording",
            )

    def _find_files(self):
        listed = []
        if self.metadata is not None:
            for rel in self.metadata.get("relative_file_paths") or []:
                listed.append(self.path / PurePath(str(rel)).name)
        present = sorted(
            (p for p in self.path.iterdir() if p.is_file() and self._storage_of(p)), key=_natural
        )
        if self.metadata is None:
            if not present:
                raise BagError(
                    f"bag {self.path}: no metadata.yaml and no storage files (.mcap, .db3) in it"
                )
            kinds = {k for p in present if (k := self._storage_of(p))}
            if len(kinds) > 1:
                self.problem(
                    "warning", f"storage files of several kinds in {self.path}: {sorted(kinds)}"
                )
            self.storage = self._storage_of(present[0])
            self.files = present
            return
        for p in listed:
            if not p.exists():
                self.problem("error", f"storage file {p.name} listed in {METADATA} is missing")
        files = [p for p in listed if p.exists()]
        for p in present:
            if p not in listed:
                self.problem(
                    "warning",
                    f"storage file {p.name} is in the bag folder but not "
                    f"listed in {METADATA}; read too",
                )
                files.append(p)
        if not files:
            raise BagError(
                f"bag {self.path}: none of the storage files listed in {METADATA} "
                f"exists ({', '.join(p.name for p in listed) or 'none listed'})"
            )
        self.files = files
        if self.storage is None:
            self.storage = self._storage_of(files[0])

    def _open_file(self, f: Path):
        kind = self._storage_of(f)
        src = f
        if f.name.endswith(".zstd") or self.compression_mode == "file":
            try:
                src = self._decompress_file(f)
            except Exception as exc:  # noqa: BLE001
                self.problem("error", f"{f.name}: cannot decompress ({exc})")
                return
        try:
            scan: StorageScan = McapScan(src) if kind == "mcap" else Sqlite3Scan(src)
        except (McapFormatError, ValueError, OSError) as exc:
            self.problem("error", f"{f.name}: cannot be read: {exc}")
            return
        for sev, text in scan.problems:
            self.problem(sev, text.replace(src.name, f.name) if src != f else text)
        scan.problems.clear()
        mapping = {}
        if isinstance(scan, McapScan):
            for cid, ch in scan.channels.items():
                schema = scan.schemas.get(ch["schema_id"])
                stored = schema[0] if schema else ""
                meta = ch["metadata"]
                topic = self._topic(
                    ch["topic"],
                    stored,
                    f,
                    meta.get("offered_qos_profiles", ""),
                    meta.get("topic_type_hash", ""),
                    schema[2] if schema else "",
                    schema[1] if schema else "",
                    ch["message_encoding"],
                )
                topic.message_count += scan.counts.get(cid, 0)
                mapping[cid] = topic
        else:
            for tid, row in scan.topics.items():
                d = scan.definitions.get(row["type"]) or scan.definitions.get(
                    normalize_type(row["type"])
                )
                topic = self._topic(
                    row["name"],
                    row["type"],
                    f,
                    row["offered_qos_profiles"],
                    row["type_description_hash"],
                    d[1] if d else "",
                    d[0] if d else "",
                    row["serialization_format"],
                )
                topic.message_count += scan.counts.get(tid, 0)
                mapping[tid] = topic
        for counts, what in (
            (scan.out_of_order, "out of timestamp order (they are yielded in timestamp order)"),
            (
                scan.duplicates,
                "with the same timestamp as the previous message of the topic (all kept)",
            ),
        ):
            for local, n in counts.items():
                name = mapping[local].name if local in mapping else f"#{local}"
                self.problem("warning", f"{f.name}: topic {name}: {n} messages {what}")
        unknown = set(scan.counts) - set(mapping)
        if unknown and getattr(scan, "_salvaged", None) is not None:
            self._attribute_by_data(f, scan, mapping, unknown)
            unknown = set(scan.counts) - set(mapping)
        for local in unknown:
            self.problem(
                "error",
                f"{f.name}: {scan.counts[local]} messages of an undeclared "
                f"channel/topic id {local} cannot be attributed to a topic",
            )
        if self.ros_distro is None and isinstance(scan, Sqlite3Scan) and scan.ros_distro:
            self.ros_distro = scan.ros_distro
        self._scans.append((f, scan, mapping))

    def _attribute_by_data(self, f, scan, mapping, unknown):
        """Salvaged rows whose topics row is lost: find the metadata.yaml topic they fit."""
        if not self.metadata:
            return
        candidates = []
        for item in self.metadata.get("topics_with_message_count") or []:
            tm = item.get("topic_metadata") or {}
            if tm.get("name") and tm.get("type"):
                candidates.append(tm)
        taken = {t.name for t in mapping.values()}
        samples: dict[int, list] = {}
        for _ts, _rowid, tid, data in scan._salvaged:
            if tid in unknown and len(samples.setdefault(tid, [])) < 5:
                samples[tid].append(data)
        for tid in sorted(unknown):
            fits = []
            for tm in candidates:
                if tm["name"] in taken:
                    continue
                typ = normalize_type(tm["type"])
                probe = TypeRegistry()
                try:
                    for data in samples.get(tid, []):
                        probe.decode(typ, data)
                except DefinitionError:
                    continue
                fits.append(tm)
            if len(fits) == 1:
                tm = fits[0]
                topic = self._topic(
                    tm["name"],
                    tm["type"],
                    f,
                    tm.get("offered_qos_profiles", ""),
                    tm.get("type_description_hash", ""),
                    "",
                    "",
                    tm.get("serialization_format", "cdr"),
                )
                topic.message_count += scan.counts.get(tid, 0)
                mapping[tid] = topic
                taken.add(tm["name"])
                self.problem(
                    "warning",
                    f"{f.name}: the topics row of id {tid} is lost; its "
                    f"{scan.counts.get(tid, 0)} messages fit only "
                    f"{tm['name']} ({tm['type']}) of {METADATA}: "
                    f"attributed to it",
                )

    def _decompress_file(self, f: Path) -> Path:
        try:
            from compression import zstd
        except ImportError:
            from backports import zstd
        tmp = tempfile.mkdtemp(prefix="slipsole_bags_")
        self._tmpdirs.append(tmp)
        out = Path(tmp, f.name[:-5] if f.name.endswith(".zstd") else f.name)
        with open(f, "rb") as src, zstd.open(src, "rb") as zin, open(out, "wb") as dst:
            shutil.copyfileobj(zin, dst)
        return out

    def _topic(self, name, stored_type, f, qos_text, type_hash, msgdef, enc, fmt) -> Topic:
        stored_type = stored_type or ""
        typ = normalize_type(stored_type) if stored_type else ""
        if not typ and self.metadata:
            for item in self.metadata.get("topics_with_message_count") or []:
                tm = item.get("topic_metadata") or {}
                if tm.get("name") == name:
                    stored_type = tm.get("type", "")
                    typ = normalize_type(stored_type)
        if stored_type and typ != stored_type:
            self.problem("info", f"topic {name}: old-style type name {stored_type} read as {typ}")
        try:
            qos = qosmod.parse_profiles(qos_text)
        except qosmod.QosError as exc:
            self.problem("warning", f"{f.name}: topic {name}: {exc}")
            qos = []
        topic = self.topics.get((name, typ))
        if topic is None:
            topic = Topic(
                name,
                typ,
                stored_type,
                fmt or "cdr",
                qos,
                None,
                type_hash or "",
                msgdef or "",
                enc or "",
            )
            self.topics[(name, typ)] = topic
        else:
            if msgdef and not topic.msgdef:
                topic.msgdef, topic.msgdef_encoding = msgdef, enc
            if qos and not topic.qos:
                topic.qos = qos
        return topic

    def _merge_metadata(self):
        if self.metadata is None:
            # the mcap writer's own copy of metadata.yaml (rosbag2 writes it on close)
            for _f, scan, _m in self._scans:
                text = (
                    getattr(scan, "metadata", {}).get("rosbag2", {}).get("serialized_metadata")
                    if isinstance(getattr(scan, "metadata", None), dict)
                    else None
                )
                if text is None:
                    text = getattr(scan, "metadata_text", None)
                if text:
                    try:
                        info = qosmod.safe_load(text)
                        self.version = info.get("version", self.version)
                        self.ros_distro = self.ros_distro or info.get("ros_distro")
                    except (yaml.YAMLError, AttributeError):
                        pass
                    break
            return
        total_meta = self.metadata.get("message_count")
        for item in self.metadata.get("topics_with_message_count") or []:
            try:
                tm = item["topic_metadata"]
                name, stored = tm["name"], tm.get("type", "")
            except (KeyError, TypeError):
                self.problem("warning", f"{METADATA}: a topic entry is malformed: {item!r}")
                continue
            typ = normalize_type(stored) if stored else ""
            topic = self.topics.get((name, typ))
            if topic is None:
                same = [t for t in self.topics.values() if t.name == name]
                if same:
                    topic = same[0]
                    self.problem(
                        "warning",
                        f"topic {name}: {METADATA} says type {stored}, the "
                        f"storage file {topic.stored_type}",
                    )
                else:
                    topic = Topic(name, typ, stored, tm.get("serialization_format", "cdr"))
                    self.topics[(name, typ)] = topic
            try:
                topic.qos_metadata = qosmod.parse_profiles(tm.get("offered_qos_profiles"))
            except qosmod.QosError as exc:
                self.problem("warning", f"{METADATA}: topic {name}: {exc}")
                topic.qos_metadata = []
            if not topic.qos and topic.qos_metadata:
                topic.qos = topic.qos_metadata
            elif topic.qos_metadata and all(p in topic.qos_metadata for p in topic.qos):
                # publishers that came after the storage file declared the topic
                topic.qos = topic.qos_metadata
            elif topic.qos_metadata and topic.qos != topic.qos_metadata:
                self.problem(
                    "warning",
                    f"topic {name}: the QoS in {METADATA} differs from the "
                    f"QoS stored with the data; using the stored one "
                    f"({qosmod.describe(topic.qos[0])})",
                )
            if not topic.type_hash:
                topic.type_hash = tm.get("type_description_hash", "") or ""
            topic.metadata_count = item.get("message_count")
            if (
                isinstance(topic.metadata_count, int)
                and topic.metadata_count != topic.message_count
            ):
                self.problem(
                    "warning",
                    f"topic {name}: {METADATA} lists {topic.metadata_count} "
                    f"messages, the storage files hold {topic.message_count}",
                )
        if isinstance(total_meta, int) and total_meta != self.message_count:
            self.problem(
                "warning",
                f"{METADATA} lists {total_meta} messages in all, the storage "
                f"files hold {self.message_count}",
            )

    def _register_definitions(self):
        done = set()
        for topic in self.topics.values():
            if not topic.msgdef or topic.type in done:
                continue
            done.add(topic.type)
            try:
                self.registry.add_bag_definition(topic.type, topic.msgdef_encoding, topic.msgdef)
            except Exception as exc:  # noqa: BLE001 - any parse error: report, go on
                self.problem(
                    "warning",
                    f"the definition of {topic.type} stored in the bag cannot be used ({exc})",
                )

    def _check(self):
        for topic in self.topics.values():
            if topic.serialization_format not in ("cdr", ""):
                self.problem(
                    "warning",
                    f"topic {topic.name}: serialization format "
                    f"{topic.serialization_format!r} cannot be decoded "
                    f"(read raw only)",
                )
            elif topic.message_count and not topic.type:
                self.problem("error", f"topic {topic.name}: no type recorded")
            elif topic.message_count and not self.registry.can_decode(topic.type):
                self.problem(
                    "warning",
                    f"topic {topic.name}: no definition for {topic.type} in "
                    f"the bag or the type store: its messages are read raw "
                    f"but cannot be decoded",
                )

    # -- properties
    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics.values())

    @property
    def start_ns(self) -> int | None:
        starts = [s for _f, scan, _m in self._scans if (s := _scan_start(scan)) is not None]
        return min(starts) if starts else None

    @property
    def end_ns(self) -> int | None:
        ends = [e for _f, scan, _m in self._scans if (e := _scan_end(scan)) is not None]
        return max(ends) if ends else None

    @property
    def duration_ns(self) -> int:
        start, end = self.start_ns, self.end_ns
        if start is None or end is None:
            return 0
        return end - start

    def select(self, topics=None) -> list[Topic]:
        """Topics of the bag matching ``topics`` (names; None = all); missing names warned."""
        if topics is None:
            return list(self.topics.values())
        out: list[Topic] = []
        for name in topics:
            found = [t for t in self.topics.values() if _same_topic(t.name, name)]
            if not found:
                have = ", ".join(sorted({t.name for t in self.topics.values()}))
                self.problem(
                    "warning", f"requested topic {name} is not in the bag (it has: {have})"
                )
            out.extend(t for t in found if t not in out)
        return out

    # -- messages
    def messages(self, topics=None, start_ns=None, stop_ns=None):
        """Every message (of ``topics``, within [start_ns, stop_ns)) in timestamp order."""
        wanted = {t.key for t in self.select(topics)}
        decompress = None
        if self.compression_mode == "message":
            try:
                from compression import zstd
            except ImportError:
                from backports import zstd
            decompress = zstd.decompress

        def source(scan, mapping):
            for ts, local, data in scan.messages():
                topic = mapping.get(local)
                if topic is None or topic.key not in wanted:
                    continue
                if start_ns is not None and ts < start_ns:
                    continue
                if stop_ns is not None and ts >= stop_ns:
                    continue
                yield ts, topic, data

        sources = [source(scan, mapping) for _f, scan, mapping in self._scans]
        merged = sources[0] if len(sources) == 1 else heapq.merge(*sources, key=lambda x: x[0])
        for ts, topic, data in merged:
            if decompress is not None:
                try:
                    data = decompress(data)
                except Exception as exc:  # noqa: BLE001
                    self.problem(
                        "error",
                        f"topic {topic.name}: a message at {ts} cannot be "
                        f"decompressed ({exc}); skipped",
                    )
                    continue
            yield BagMessage(topic.name, topic.type, topic.msgdef, ts, data)
        for _f, scan, _m in self._scans:
            for sev, text in scan.problems:
                self.problem(sev, text)
            scan.problems.clear()

    def raw_columns(self, topics=None) -> dict[str, RawColumn]:
        """The raw payloads of ``topics`` (default all), by topic name, without decoding.

        The same messages in the same order as ``messages`` (log time, stable), read without
        a Python object per message: the fast path of offline evaluation.
        """
        wanted = {t.key: t for t in self.select(topics)}
        pieces: dict[tuple, list] = {k: [] for k in wanted}
        decompress = None
        if self.compression_mode == "message":
            try:
                from compression import zstd
            except ImportError:
                from backports import zstd
            decompress = zstd.decompress
        for _f, scan, mapping in self._scans:
            local = {lid: t.key for lid, t in mapping.items() if t.key in wanted}
            if not local:
                continue
            if isinstance(scan, McapScan):
                for seg in sorted(scan.segments, key=lambda sg: (sg.start, sg.offset)):
                    buf, lt, ch, off, ln = scan.segment_index(seg)
                    for lid, key in local.items():
                        sel = ch == lid
                        if sel.any():
                            pieces[key].append((buf, lt[sel], off[sel], ln[sel]))
            else:
                for lid, key in local.items():
                    ts, datas = scan.topic_messages(lid)
                    if ts:
                        pieces[key].append(_join(ts, datas))
        for _f, scan, _m in self._scans:
            for sev, text in scan.problems:
                self.problem(sev, text)
            scan.problems.clear()
        out = {}
        for key, t in wanted.items():
            col = RawColumn(t, pieces[key])
            if decompress is not None and len(col):
                datas = []
                keep = []
                for i in range(len(col)):
                    try:
                        datas.append(decompress(col.payload(i)))
                        keep.append(i)
                    except Exception as exc:  # noqa: BLE001
                        self.problem(
                            "error",
                            f"topic {t.name}: a message at "
                            f"{int(col.log_time[i])} cannot be decompressed "
                            f"({exc}); skipped",
                        )
                col = RawColumn(t, [_join(list(col.log_time[keep]), datas)] if datas else [])
            if t.name in out:  # the same name with two types: keep both apart
                out[f"{t.name} [{t.type}]"] = col
            else:
                out[t.name] = col
        return out

    def columns(self, topics=None, fields=None) -> dict[str, Columns]:
        """Decoded ``topics`` as numpy columns (``columnar.Columns``), by topic name.

        Column-wise where the topic's messages share a layout (sensor streams), else decoded
        per message with the same rosbags definitions as ``decode``; a topic whose type
        cannot be decoded is reported (naming the type) and left out, as ``decoded`` does.
        ``fields``: topic name -> the numeric fields wanted (``columnar.decode_columns``);
        a topic not in it gets every field.
        """
        out = {}
        for name, raw in self.raw_columns(topics).items():
            t = raw.topic
            cols = None
            if t.type not in self.registry.alt and self.registry.has(t.type):
                try:
                    cols = decode_columns(
                        self.registry.store.fielddefs,
                        t.name,
                        t.type,
                        raw,
                        (fields or {}).get(t.name),
                    )
                except Unsupported:
                    cols = None
            if cols is None:
                objs, times = [], []
                try:
                    for i in range(len(raw)):
                        msg = BagMessage(
                            t.name, t.type, t.msgdef, int(raw.log_time[i]), raw.payload(i)
                        )
                        objs.append(self.decode(msg))
                        times.append(msg.stamp_ns)
                except DefinitionError as exc:
                    self.problem("error", f"topic {t.name}: {exc}")
                    if not objs:
                        continue
                cols = Columns.from_objects(t.name, t.type, times, objs)
            out[name] = cols
        return out

    def decode(self, msg: BagMessage):
        """Decode one message (rosbags object); DefinitionError names the type."""
        try:
            return self.registry.decode(msg.type, msg.data)
        finally:
            for sev, text in self.registry.notes:
                self.problem(sev, f"topic {msg.topic}: {text}")
            self.registry.notes.clear()

    def decoded(self, topics=None, strict=False):
        """(BagMessage, decoded object) for every decodable message.

        Topics whose type cannot be decoded are reported once (naming the type) and skipped;
        all others are still yielded. With ``strict``, a DefinitionError naming every such
        type is raised after the last message.
        """
        failed: dict[str, str] = {}
        for msg in self.messages(topics):
            if msg.topic in failed:
                continue
            try:
                obj = self.decode(msg)
            except DefinitionError as exc:
                failed[msg.topic] = str(exc)
                self.problem("error", f"topic {msg.topic}: {exc}")
                continue
            yield msg, obj
        if strict and failed:
            raise DefinitionError("; ".join(f"{t}: {e}" for t, e in failed.items()))


def _join(ts: list, datas: list):
    """One piece (buffer, log_time, offset, length) from lists of stamps and payloads."""
    ln = np.fromiter((len(d) for d in datas), dtype=np.int64, count=len(datas))
    off = np.zeros(len(datas), dtype=np.int64)
    if len(datas) > 1:
        np.cumsum(ln[:-1], out=off[1:])
    return (np.frombuffer(b"".join(datas), dtype=np.uint8), np.asarray(ts, dtype=np.int64), off, ln)


def _scan_start(scan):
    if isinstance(scan, McapScan):
        return min((s.start for s in scan.segments), default=None)
    salv = getattr(scan, "_salvaged", None)
    if salv is not None:
        return salv[0][0] if salv else None
    row = scan._db.execute("SELECT MIN(timestamp) FROM messages").fetchone()
    return row[0]


def _scan_end(scan):
    if isinstance(scan, McapScan):
        return max((s.end for s in scan.segments), default=None)
    salv = getattr(scan, "_salvaged", None)
    if salv is not None:
        return salv[-1][0] if salv else None
    row = scan._db.execute("SELECT MAX(timestamp) FROM messages").fetchone()
    return row[0]


# ----------------------------------------------------------------------------- writing


@dataclass
class _WTopic:
    id: int
    name: str
    type: str
    msgdef: str
    msgdef_encoding: str
    type_hash: str
    qos: list
    serialization_format: str = "cdr"
    count: int = 0


class BagWriter:
    """Write a rosbag2 bag (version 9); see the module doc."""

    VERSION = 9

    def __init__(
        self,
        path,
        storage: str = "mcap",
        *,
        max_bag_size: int = 0,
        max_bag_duration_s: float = 0.0,
        compression: str = "none",
        chunk_size: int = 1 << 20,
        flush_period_s: float = 0.2,
        ros_distro: str = "jazzy",
        custom_data: dict | None = None,
    ):
        if storage not in _EXT:
            raise BagError(f"unknown storage {storage!r} (mcap or sqlite3)")
        if storage == "sqlite3" and compression not in ("none", ""):
            raise BagError("sqlite3 storage has no chunk compression (use mcap)")
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"{self.path} exists already: not overwriting it")
        try:
            self.path.mkdir(parents=True)
        except FileExistsError:
            raise FileExistsError(f"{self.path} exists already: not overwriting it") from None
        self.storage = storage
        self.max_bag_size = int(max_bag_size or 0)
        self.max_bag_duration_ns = int((max_bag_duration_s or 0) * 1e9)
        self.compression = compression
        self.chunk_size = chunk_size
        self.flush_period_s = flush_period_s
        self.ros_distro = ros_distro
        self.custom_data = dict(custom_data or {})
        self._topics: list[_WTopic] = []
        self._files: list[dict] = []
        self._file: McapWriter | Sqlite3Writer  # the open storage file, set by _open_file
        self._pending_since: float | None = None
        self.closed = False
        self._open_file()
        self.write_metadata()

    # -- files
    def _open_file(self):
        index = len(self._files)
        name = f"{self.path.name}_{index}{_EXT[self.storage]}"
        fpath = self.path / name
        if self.storage == "mcap":
            self._file = McapWriter(
                fpath,
                chunk_size=self.chunk_size,
                compression="" if self.compression in ("none", "") else self.compression,
            )
        else:
            self._file = Sqlite3Writer(fpath, ros_distro=self.ros_distro)
        self._files.append({"path": name, "start": None, "end": None, "count": 0})
        self._schema_ids: dict[str, int] = {}
        for t in self._topics:
            self._declare(t)

    def _declare(self, t: _WTopic):
        qos_text = qosmod.dump_profiles_string(t.qos)
        f = self._file
        if isinstance(f, McapWriter):
            sid = self._schema_ids.get(t.type)
            if sid is None:
                sid = len(self._schema_ids) + 1
                self._schema_ids[t.type] = sid
                f.add_schema(sid, t.type, t.msgdef_encoding or "ros2msg", t.msgdef)
            f.add_channel(
                t.id,
                sid,
                t.name,
                t.serialization_format,
                {"offered_qos_profiles": qos_text, "topic_type_hash": t.type_hash},
            )
        else:
            f.add_topic(
                t.id,
                t.name,
                t.type,
                t.serialization_format,
                qos_text,
                t.type_hash,
                t.msgdef,
                t.msgdef_encoding or "ros2msg",
            )

    def _close_file(self):
        meta = self._metadata_text(closed=True)
        if isinstance(self._file, McapWriter):
            self._file.close({"rosbag2": {"serialized_metadata": meta}})
        else:
            self._file.close(self.VERSION, meta)

    def split(self):
        """Close the current storage file and continue in a new one."""
        self._close_file()
        self._open_file()
        self._pending_since = None
        self.write_metadata()

    # -- topics and messages
    def add_topic(
        self,
        name: str,
        msgtype: str,
        *,
        msgdef: str = "",
        msgdef_encoding: str = "ros2msg",
        type_hash: str = "",
        qos=None,
        serialization_format: str = "cdr",
    ) -> int:
        t = _WTopic(
            len(self._topics) + 1,
            name,
            normalize_type(msgtype),
            msgdef or "",
            msgdef_encoding or "ros2msg",
            type_hash or "",
            list(qos or []),
            serialization_format,
        )
        self._topics.append(t)
        self._declare(t)
        self.write_metadata()
        return t.id

    def set_qos(self, topic_id: int, qos: list):
        t = self._topics[topic_id - 1]
        t.qos = list(qos)
        if isinstance(self._file, Sqlite3Writer):
            self._file.update_qos(topic_id, qosmod.dump_profiles_string(t.qos))
        self.write_metadata()

    def write(self, topic_id: int, stamp_ns: int, data: bytes):
        info = self._files[-1]
        if (
            self.max_bag_duration_ns
            and info["count"]
            and stamp_ns - info["start"] >= self.max_bag_duration_ns
        ):
            self.split()
            info = self._files[-1]
        self._file.write(topic_id, stamp_ns, data)
        self._topics[topic_id - 1].count += 1
        info["count"] += 1
        if info["start"] is None or stamp_ns < info["start"]:
            info["start"] = stamp_ns
        if info["end"] is None or stamp_ns > info["end"]:
            info["end"] = stamp_ns
        now = time.monotonic()
        if self._pending_since is None:
            self._pending_since = now
        elif now - self._pending_since >= self.flush_period_s:
            self.flush()
        if self.max_bag_size and self._file.size >= self.max_bag_size:
            self.split()

    def flush(self):
        """Hand everything written so far to the OS (survives a kill of this process)."""
        self._file.flush()
        self._pending_since = None

    def tick(self):
        """Flush if the oldest unflushed message is older than the flush period."""
        if (
            self._pending_since is not None
            and time.monotonic() - self._pending_since >= self.flush_period_s
        ):
            self.flush()

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self._topics)

    @property
    def counts(self) -> dict[str, int]:
        return {t.name: t.count for t in self._topics}

    @property
    def files(self) -> list[str]:
        return [f["path"] for f in self._files]

    @property
    def bytes_written(self) -> int:
        total = 0
        for f in self._files[:-1]:
            try:
                total += os.path.getsize(self.path / f["path"])
            except OSError:
                pass
        return total + self._file.size

    # -- metadata
    def _info(self, closed: bool) -> dict:
        starts = [f["start"] for f in self._files if f["start"] is not None]
        ends = [f["end"] for f in self._files if f["end"] is not None]
        start = min(starts) if starts else 0
        end = max(ends) if ends else 0
        custom = dict(self.custom_data)
        custom[STATE_KEY] = "closed" if closed else "recording"
        return {
            "version": self.VERSION,
            "storage_identifier": self.storage,
            "duration": {"nanoseconds": end - start},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": t.serialization_format,
                        "offered_qos_profiles": qosmod.dump_profiles_list(t.qos),
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.count,
                }
                for t in self._topics
            ],
            "compression_format": "" if self.compression in ("none", "") else self.compression,
            "compression_mode": "",
            "relative_file_paths": [f["path"] for f in self._files],
            "files": [
                {
                    "path": f["path"],
                    "starting_time": {"nanoseconds_since_epoch": f["start"] or 0},
                    "duration": {"nanoseconds": (f["end"] or 0) - (f["start"] or 0)},
                    "message_count": f["count"],
                }
                for f in self._files
            ],
            "custom_data": custom,
            "ros_distro": self.ros_distro,
        }

    def _metadata_text(self, closed: bool) -> str:
        return yaml.safe_dump(self._info(closed), default_flow_style=False, sort_keys=False)

    def write_metadata(self, closed: bool = False):
        doc = {"rosbag2_bagfile_information": self._info(closed)}
        tmp = self.path / (METADATA + ".tmp")
        tmp.write_text(yaml.safe_dump(doc, default_flow_style=False, sort_keys=False))
        os.replace(tmp, self.path / METADATA)

    def close(self):
        if self.closed:
            return
        self._close_file()
        self.write_metadata(closed=True)
        self.closed = True

    def abort(self):
        """Stop without a summary (as a killed writer would), keeping what is on disk."""
        if not self.closed:
            self._file.abort()
            self.closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
