"""sqlite3 storage (rosbag2_storage_default_plugins' schema), without ROS.

Writer: the schema rosbag2 Jazzy writes (schema version 4: ``schema``, ``metadata``,
``topics`` with ``type_description_hash``, ``message_definitions``, ``messages``), in WAL mode
with a commit every flush period, so a killed writer leaves every committed transaction in
the write-ahead log. Closing checkpoints the log into the .db3 and switches back to a
rollback journal, so a closed bag is the single .db3 file rosbag2 expects.

Reader: opens read-only (never writes into a bag: a leftover ``-wal`` is read from a temporary
copy). A file that sqlite refuses as damaged (cut, corrupt) is salvaged page by page: every
intact table row of ``topics``, ``message_definitions`` and ``messages`` is recovered.
"""

from __future__ import annotations

import os
import shutil
import sqlite3
import struct
import tempfile
from typing import TypeAlias

SCHEMA_VERSION = 4

# one value of an sqlite3 record (NULL, INTEGER, REAL, BLOB, TEXT)
SqlValue: TypeAlias = int | float | bytes | str | None

_SCHEMA = """
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL,
                      metadata TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                    serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
                    type_description_hash TEXT NOT NULL);
CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL,
                                 encoding TEXT NOT NULL,
                                 encoded_message_definition TEXT NOT NULL,
                                 type_description_hash TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                      timestamp INTEGER NOT NULL, data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
"""


class Sqlite3Writer:
    """Write one rosbag2 .db3 file; refuses to overwrite an existing file."""

    def __init__(self, path, ros_distro: str = "jazzy"):
        self.path = os.fspath(path)
        if os.path.exists(self.path):
            raise FileExistsError(f"{self.path} exists already: not overwriting it")
        self._db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.executescript(_SCHEMA)
        self._db.execute("INSERT INTO schema VALUES (?, ?)", (SCHEMA_VERSION, ros_distro))
        self._pending: list[tuple[int, int, bytes]] = []
        self._defined: set[str] = set()
        self.messages = 0
        self.closed = False

    @property
    def size(self) -> int:
        total = 0
        for suffix in ("", "-wal"):
            try:
                total += os.path.getsize(self.path + suffix)
            except OSError:
                pass
        return total + sum(len(x[2]) + 24 for x in self._pending)

    @property
    def pending(self) -> int:
        return len(self._pending)

    def add_topic(
        self,
        topic_id: int,
        name: str,
        msgtype: str,
        serialization_format: str,
        offered_qos: str,
        type_hash: str,
        msgdef: str,
        msgdef_encoding: str,
    ):
        self.flush()
        self._db.execute(
            "INSERT INTO topics VALUES (?, ?, ?, ?, ?, ?)",
            (topic_id, name, msgtype, serialization_format, offered_qos, type_hash),
        )
        if msgtype not in self._defined:
            self._db.execute(
                "INSERT INTO message_definitions (topic_type, encoding, "
                "encoded_message_definition, type_description_hash) VALUES (?, ?, ?, ?)",
                (msgtype, msgdef_encoding, msgdef, type_hash),
            )
            self._defined.add(msgtype)

    def update_qos(self, topic_id: int, offered_qos: str):
        self.flush()
        self._db.execute(
            "UPDATE topics SET offered_qos_profiles=? WHERE id=?", (offered_qos, topic_id)
        )

    def write(self, topic_id: int, timestamp: int, data: bytes):
        self._pending.append((topic_id, timestamp, data))
        self.messages += 1

    def flush(self):
        """Commit pending messages (one transaction)."""
        if self._pending:
            rows, self._pending = self._pending, []
            self._db.execute("BEGIN")
            self._db.executemany(
                "INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)", rows
            )
            self._db.execute("COMMIT")

    def close(self, metadata_version: int = 9, metadata: str = ""):
        if self.closed:
            return
        self.flush()
        self._db.execute(
            "INSERT INTO metadata (metadata_version, metadata) VALUES (?, ?)",
            (metadata_version, metadata),
        )
        self._db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        self._db.execute("PRAGMA journal_mode=DELETE")
        self._db.close()
        self.closed = True

    def abort(self):
        if not self.closed:
            self.flush()
            self._db.close()
            self.closed = True


# ----------------------------------------------------------------------------- reading


class Sqlite3Scan:
    """Read one .db3 file robustly.

    Attributes after construction: ``topics`` (id -> dict name, type, serialization_format,
    offered_qos_profiles, type_description_hash), ``definitions`` (type -> (encoding, text,
    hash)), ``schema_version``, ``ros_distro``, ``metadata_text`` (last metadata row) and
    ``problems`` [(severity, text)].
    """

    def __init__(self, path):
        self.path = os.fspath(path)
        self.problems: list[tuple[str, str]] = []
        self.topics: dict[int, dict] = {}
        self.definitions: dict[str, tuple[str, str, str]] = {}
        self.schema_version: int | None = None
        self.ros_distro: str | None = None
        self.metadata_text: str | None = None
        self.counts: dict[int, int] = {}
        self.out_of_order: dict[int, int] = {}
        self.duplicates: dict[int, int] = {}
        self._tmpdir: str | None = None
        self._db: sqlite3.Connection | None = None  # None when closed or salvaged
        # (timestamp, rowid, topic_id, data) of every message, when carved page by page
        self._salvaged: list[tuple[int, int, int, bytes]] | None = None
        self._open()

    def _problem(self, severity, text):
        self.problems.append((severity, f"{os.path.basename(self.path)}: {text}"))

    def _conn(self) -> sqlite3.Connection:
        """The open database; an error once closed (a salvaged file has none)."""
        if self._db is None:
            raise ValueError(f"{self.path}: no open database (closed, or salvaged)")
        return self._db

    def close(self):
        if self._db is not None:
            self._db.close()
            self._db = None
        if self._tmpdir is not None:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            self._tmpdir = None

    def _open(self):
        size = os.path.getsize(self.path)
        if size == 0:
            raise ValueError(f"{self.path} is empty")
        with open(self.path, "rb") as f:
            head = f.read(100)
        if not head.startswith(b"SQLite format 3\x00"):
            raise ValueError(f"{self.path} is not an sqlite3 database (bad header)")
        path = self.path
        if os.path.exists(self.path + "-wal") and os.path.getsize(self.path + "-wal") > 0:
            # Not closed cleanly: read the committed transactions of the log from a copy,
            # so that the bag itself is never written to.
            self._tmpdir = tempfile.mkdtemp(prefix="slipsole_bags_")
            path = os.path.join(self._tmpdir, os.path.basename(self.path))
            shutil.copyfile(self.path, path)
            shutil.copyfile(self.path + "-wal", path + "-wal")
            self._problem(
                "warning",
                "not closed cleanly (write-ahead log present: the writer "
                "was killed?); its committed transactions were read",
            )
            uri = f"file:{path}?mode=ro"
            try:
                # recovery of the log needs a writable connection: on the copy only
                sqlite3.connect(path).close()
            except sqlite3.Error:
                pass
        else:
            uri = f"file:{path}?immutable=1"
        try:
            db = sqlite3.connect(uri, uri=True, check_same_thread=False)
            self._db = db
            self._read_tables()
            check = db.execute("PRAGMA quick_check").fetchone()
            if check is None or check[0] != "ok":
                raise sqlite3.DatabaseError(f"integrity check: {check[0] if check else '?'}")
            self._quality_sql()
        except sqlite3.DatabaseError as exc:
            if self._db is not None:
                self._db.close()
                self._db = None
            reason = str(exc)
            page_size, pages = _header_pages(head)
            if page_size and pages and size < page_size * pages:
                reason = (
                    f"truncated: {size} bytes, the header says {pages} pages of "
                    f"{page_size} bytes ({page_size * pages} bytes)"
                )
            self._problem("error", f"damaged database ({reason}); salvaging rows page by page")
            self._carve(path)

    def _read_tables(self):
        db = self._conn()
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if not {"topics", "messages"} <= tables:
            raise sqlite3.DatabaseError("missing the topics or messages table")
        cols = [r[1] for r in db.execute("PRAGMA table_info(topics)")]
        if "schema" in tables:
            row = db.execute("SELECT * FROM schema").fetchone()
            if row:
                self.schema_version, self.ros_distro = row[0], row[1]
        sel = [
            "id",
            "name",
            "type",
            "serialization_format",
            "offered_qos_profiles" if "offered_qos_profiles" in cols else "''",
            "type_description_hash" if "type_description_hash" in cols else "''",
        ]
        for row in db.execute(f"SELECT {', '.join(sel)} FROM topics ORDER BY id"):
            self.topics[row[0]] = {
                "name": row[1],
                "type": row[2],
                "serialization_format": row[3],
                "offered_qos_profiles": row[4],
                "type_description_hash": row[5],
            }
        if "message_definitions" in tables:
            for t, enc, text, h in db.execute(
                "SELECT topic_type, encoding, encoded_message_definition, "
                "type_description_hash FROM message_definitions ORDER BY id"
            ):
                self.definitions.setdefault(t, (enc, text, h))
        if "metadata" in tables:
            row = db.execute("SELECT metadata FROM metadata ORDER BY id DESC LIMIT 1").fetchone()
            if row:
                self.metadata_text = row[0]

    def _quality_sql(self):
        db = self._conn()
        for tid, n in db.execute("SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id"):
            self.counts[tid] = n
        # storage order is insertion (id) order; out of order = a timestamp smaller than the
        # previous message's of the same topic, duplicate = the same timestamp
        rows = db.execute(
            "SELECT topic_id, SUM(d < 0), SUM(d = 0) FROM (SELECT topic_id, timestamp - "
            "LAG(timestamp) OVER (PARTITION BY topic_id ORDER BY id) AS d FROM messages) "
            "WHERE d IS NOT NULL GROUP BY topic_id"
        ).fetchall()
        for tid, ooo, dup in rows:
            if ooo:
                self.out_of_order[tid] = ooo
            if dup:
                self.duplicates[tid] = dup

    def messages(self):
        """(timestamp, topic_id, data) in timestamp order (then insertion order)."""
        if self._salvaged is not None:
            for ts, _rowid, tid, data in self._salvaged:
                yield ts, tid, data
            return
        db = self._conn()
        try:
            for tid, ts, data in db.execute(
                "SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id"
            ):
                yield ts, tid, bytes(data)
        except sqlite3.DatabaseError as exc:
            self._problem("error", f"reading stopped: {exc}")

    def topic_messages(self, tid: int) -> tuple[list, list]:
        """(timestamps, data) of one topic, in the order ``messages`` yields them."""
        if self._salvaged is not None:
            rows = [(ts, data) for ts, _rowid, t, data in self._salvaged if t == tid]
        else:
            db = self._conn()
            try:
                rows = db.execute(
                    "SELECT timestamp, data FROM messages WHERE topic_id = ? "
                    "ORDER BY timestamp, id",
                    (tid,),
                ).fetchall()
            except sqlite3.DatabaseError as exc:
                self._problem("error", f"reading stopped: {exc}")
                rows = []
        return [r[0] for r in rows], [bytes(r[1]) for r in rows]

    # -- salvage
    def _carve(self, path):
        with open(path, "rb") as f:
            data = f.read()
        rows = carve_tables(data)
        msgs = []
        for rowid, values in rows:
            if (
                len(values) == 4
                and values[0] is None
                and isinstance(values[1], int)
                and isinstance(values[2], int)
                and isinstance(values[3], bytes)
            ):
                msgs.append((values[2], rowid, values[1], values[3]))
            elif (
                len(values) in (5, 6)
                and values[0] is None
                and all(isinstance(v, str) for v in values[1:])
            ):
                name, typ = values[1], values[2]
                if "/" in typ and len(values) >= 5 and values[3] in ("cdr", "cdr_be", ""):
                    self.topics.setdefault(
                        rowid,
                        {
                            "name": name,
                            "type": typ,
                            "serialization_format": values[3],
                            "offered_qos_profiles": values[4],
                            "type_description_hash": values[5] if len(values) > 5 else "",
                        },
                    )
                elif len(values) == 5 and values[2] in ("ros2msg", "ros2idl", "msg", "idl"):
                    self.definitions.setdefault(values[1], (values[2], values[3], values[4]))
        # de-duplicate rowids (freed pages can repeat rows), keep the first seen
        seen = set()
        uniq = []
        for m in sorted(msgs, key=lambda m: m[1]):
            if m[1] not in seen:
                seen.add(m[1])
                uniq.append(m)
        last: dict[int, int] = {}
        for ts, _rowid, tid, _d in uniq:
            self.counts[tid] = self.counts.get(tid, 0) + 1
            if tid in last:
                if ts < last[tid]:
                    self.out_of_order[tid] = self.out_of_order.get(tid, 0) + 1
                elif ts == last[tid]:
                    self.duplicates[tid] = self.duplicates.get(tid, 0) + 1
            last[tid] = ts
        uniq.sort(key=lambda m: (m[0], m[1]))
        self._salvaged = uniq
        if not self.topics:
            self._problem("error", "no topics table rows could be salvaged")
        self._problem("warning", f"salvaged {len(uniq)} messages")


def _header_pages(head: bytes):
    if len(head) < 100:
        return 0, 0
    (page_size,) = struct.unpack_from(">H", head, 16)
    if page_size == 1:
        page_size = 65536
    (pages,) = struct.unpack_from(">I", head, 28)
    return page_size, pages


def _varint(buf, pos):
    value = 0
    for i in range(9):
        b = buf[pos + i]
        if i == 8:
            return (value << 8) | b, pos + 9
        value = (value << 7) | (b & 0x7F)
        if not b & 0x80:
            return value, pos + i + 1
    return value, pos + 9


def _record(payload: bytes):
    hsize, p = _varint(payload, 0)
    types = []
    while p < hsize:
        t, p = _varint(payload, p)
        types.append(t)
    pos = hsize
    out: list[SqlValue] = []
    for t in types:
        if t == 0:
            out.append(None)
        elif 1 <= t <= 6:
            n = (1, 2, 3, 4, 6, 8)[t - 1]
            if pos + n > len(payload):
                raise ValueError("short")
            out.append(int.from_bytes(payload[pos : pos + n], "big", signed=True))
            pos += n
        elif t == 7:
            out.append(struct.unpack_from(">d", payload, pos)[0])
            pos += 8
        elif t in (8, 9):
            out.append(t - 8)
        elif t >= 12:
            n = (t - 12) // 2
            if pos + n > len(payload):
                raise ValueError("short")
            chunk = payload[pos : pos + n]
            out.append(bytes(chunk) if t % 2 == 0 else bytes(chunk).decode())
            pos += n
        else:
            raise ValueError("reserved serial type")
    return out


def carve_tables(data: bytes):
    """Every intact row of every table-leaf page of an sqlite3 file: [(rowid, values)]."""
    page_size, _pages = _header_pages(data[:100])
    if not page_size:
        return []
    reserved = data[20] if len(data) > 20 else 0
    usable = page_size - reserved
    npages = len(data) // page_size
    rows = []
    for pno in range(1, npages + 1):
        base = (pno - 1) * page_size
        hdr = base + (100 if pno == 1 else 0)
        if data[hdr] != 0x0D:
            continue
        try:
            (ncells,) = struct.unpack_from(">H", data, hdr + 3)
        except struct.error:
            continue
        for i in range(ncells):
            try:
                (cptr,) = struct.unpack_from(">H", data, hdr + 8 + 2 * i)
                cell = base + cptr
                psize, p = _varint(data, cell)
                rowid, p = _varint(data, p)
                x = usable - 35
                if psize <= x:
                    payload = data[p : p + psize]
                else:
                    m = ((usable - 12) * 32 // 255) - 23
                    k = m + ((psize - m) % (usable - 4))
                    local = k if k <= x else m
                    parts = [data[p : p + local]]
                    (ovf,) = struct.unpack_from(">I", data, p + local)
                    remaining = psize - local
                    hops = 0
                    while remaining > 0 and ovf and hops < 1 << 20:
                        obase = (ovf - 1) * page_size
                        if obase + page_size > len(data):
                            raise ValueError("overflow page missing")
                        (ovf,) = struct.unpack_from(">I", data, obase)
                        take = min(remaining, usable - 4)
                        parts.append(data[obase + 4 : obase + 4 + take])
                        remaining -= take
                        hops += 1
                    if remaining > 0:
                        raise ValueError("overflow chain broken")
                    payload = b"".join(parts)
                if len(payload) != psize:
                    raise ValueError("short payload")
                rows.append((rowid, _record(payload)))
            except (ValueError, IndexError, struct.error, UnicodeDecodeError):
                continue
    return rows
