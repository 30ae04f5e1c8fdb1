"""MCAP storage (profile ``ros2``, as rosbag2_storage_mcap writes it), without ROS.

Writer: chunked, each chunk closed (and handed to the OS) when it is older than a flush
period or larger than a size limit, so a killed writer leaves every closed chunk readable.
Schema and channel records go straight into the data section before any message uses them.
On close: data end, summary (schemas, channels, chunk indexes, statistics, metadata index,
summary offsets) and footer, so indexed readers (mcap library, rosbag2, Foxglove) work.

Reader: a linear scan that needs neither summary nor footer. It reads schemas and channels
wherever they are (data section, inside chunks, summary), checks chunk CRCs, salvages the
complete records of a chunk cut off at the end of the file, and resynchronises on the next
valid chunk after a damaged record. What it cannot read is reported as a problem.
"""

from __future__ import annotations

import heapq
import mmap
import os
import struct
import zlib
from dataclasses import dataclass, field
from typing import BinaryIO

import numpy as np
from numba import njit

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x06, 0x07, 0x08
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET = 0x0B, 0x0C, 0x0D, 0x0E
OP_DATA_END = 0x0F
_KNOWN_OPS = set(range(0x01, 0x10))

_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_REC = struct.Struct("<BQ")  # opcode, record length
_MSG = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish
_MSG_BODY = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQI")  # start, end, uncompressed size, crc


class McapFormatError(Exception):
    """The file is not MCAP, or a record is malformed."""


# ----------------------------------------------------------------------------- writing


def _string(text: str) -> bytes:
    data = text.encode()
    return _U32.pack(len(data)) + data


def _bytes(data: bytes) -> bytes:
    return _U32.pack(len(data)) + data


def _map(items: dict) -> bytes:
    body = b"".join(_string(str(k)) + _string(str(v)) for k, v in items.items())
    return _U32.pack(len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return _REC.pack(op, len(body)) + body


def _compressor(name: str):
    if name in ("", "none"):
        return "", (lambda data: data)
    if name == "zstd":
        try:
            from compression import zstd  # Python 3.14
        except ImportError:
            from backports import zstd
        return "zstd", (lambda data: zstd.compress(data))
    if name == "lz4":
        import lz4.frame

        return "lz4", (lambda data: lz4.frame.compress(data))
    raise ValueError(f"unknown chunk compression {name!r} (none, zstd, lz4)")


class McapWriter:
    """Write one MCAP file; refuses to overwrite an existing file."""

    def __init__(
        self,
        path,
        *,
        chunk_size: int = 1 << 20,
        compression: str = "",
        library: str = "slipsole_bags",
    ):
        self.path = os.fspath(path)
        self._f = open(self.path, "xb")  # noqa: SIM115 - closed in close()/abort()
        self.compression, self._compress = _compressor(compression)
        self.chunk_size = chunk_size
        self._f.write(MAGIC)
        self._f.write(_record(OP_HEADER, _string("ros2") + _string(library)))
        self._schemas: list[tuple[int, bytes]] = []  # (id, record)
        self._channels: list[tuple[int, bytes]] = []
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._counts: dict[int, int] = {}
        self._start = None
        self._end = None
        self._new_chunk()
        self.messages = 0
        self.closed = False

    def _new_chunk(self):
        self._buf = bytearray()
        self._index: dict[int, list[tuple[int, int]]] = {}
        self._cstart = None
        self._cend = None

    @property
    def size(self) -> int:
        """Bytes in the file plus the pending chunk."""
        return self._f.tell() + len(self._buf)

    @property
    def pending(self) -> int:
        """Messages not yet handed to the OS (in the open chunk)."""
        return sum(len(v) for v in self._index.values())

    def add_schema(self, schema_id: int, name: str, encoding: str, data: str) -> None:
        rec = _record(
            OP_SCHEMA,
            _U16.pack(schema_id) + _string(name) + _string(encoding) + _bytes(data.encode()),
        )
        self._schemas.append((schema_id, rec))
        self._f.write(rec)

    def add_channel(
        self, channel_id: int, schema_id: int, topic: str, message_encoding: str, metadata: dict
    ) -> None:
        rec = _record(
            OP_CHANNEL,
            _U16.pack(channel_id)
            + _U16.pack(schema_id)
            + _string(topic)
            + _string(message_encoding)
            + _map(metadata),
        )
        self._channels.append((channel_id, rec))
        self._counts.setdefault(channel_id, 0)
        self._f.write(rec)

    def write(
        self, channel_id: int, log_time: int, data: bytes, publish_time=None, sequence: int = 0
    ) -> None:
        buf = self._buf
        self._index.setdefault(channel_id, []).append((log_time, len(buf)))
        buf += _MSG.pack(
            OP_MESSAGE,
            22 + len(data),
            channel_id,
            sequence,
            log_time,
            log_time if publish_time is None else publish_time,
        )
        buf += data
        if self._cstart is None or log_time < self._cstart:
            self._cstart = log_time
        if self._cend is None or log_time > self._cend:
            self._cend = log_time
        self._counts[channel_id] = self._counts.get(channel_id, 0) + 1
        self.messages += 1
        if len(buf) >= self.chunk_size:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk (if any) and hand the file's bytes to the OS."""
        if self._buf:
            self._write_chunk()
        self._f.flush()

    def _write_chunk(self):
        raw = bytes(self._buf)
        compressed = self._compress(raw)
        start, end = self._cstart, self._cend
        body = (
            _CHUNK_HEAD.pack(start, end, len(raw), zlib.crc32(raw))
            + _string(self.compression)
            + _U64.pack(len(compressed))
            + compressed
        )
        chunk_offset = self._f.tell()
        self._f.write(_record(OP_CHUNK, body))
        chunk_length = self._f.tell() - chunk_offset
        offsets = {}
        index_start = self._f.tell()
        for cid, entries in self._index.items():
            offsets[cid] = self._f.tell()
            pairs = b"".join(struct.pack("<QQ", t, off) for t, off in entries)
            self._f.write(_record(OP_MESSAGE_INDEX, _U16.pack(cid) + _U32.pack(len(pairs)) + pairs))
        index_length = self._f.tell() - index_start
        omap = b"".join(_U16.pack(c) + _U64.pack(o) for c, o in offsets.items())
        self._chunk_indexes.append(
            _record(
                OP_CHUNK_INDEX,
                struct.pack("<QQQQ", start, end, chunk_offset, chunk_length)
                + _U32.pack(len(omap))
                + omap
                + _U64.pack(index_length)
                + _string(self.compression)
                + _U64.pack(len(compressed))
                + _U64.pack(len(raw)),
            )
        )
        self._start = start if self._start is None else min(self._start, start)
        self._end = end if self._end is None else max(self._end, end)
        self._new_chunk()

    def close(self, metadata: dict[str, dict] | None = None) -> None:
        """Write the last chunk, the summary and the footer, and close the file."""
        if self.closed:
            return
        if self._buf:
            self._write_chunk()
        f = self._f
        for name, items in (metadata or {}).items():
            offset = f.tell()
            f.write(_record(OP_METADATA, _string(name) + _map(items)))
            self._metadata_indexes.append(
                _record(
                    OP_METADATA_INDEX,
                    _U64.pack(offset) + _U64.pack(f.tell() - offset) + _string(name),
                )
            )
        f.write(_record(OP_DATA_END, _U32.pack(0)))
        summary_start = f.tell()
        groups = []

        def group(op, records):
            if records:
                start = f.tell()
                for rec in records:
                    f.write(rec)
                groups.append((op, start, f.tell() - start))

        group(OP_SCHEMA, [r for _, r in self._schemas])
        group(OP_CHANNEL, [r for _, r in self._channels])
        group(OP_CHUNK_INDEX, self._chunk_indexes)
        group(OP_METADATA_INDEX, self._metadata_indexes)
        counts = b"".join(_U16.pack(c) + _U64.pack(n) for c, n in sorted(self._counts.items()))
        stats = (
            _U64.pack(self.messages)
            + _U16.pack(len(self._schemas))
            + _U32.pack(len(self._channels))
            + _U32.pack(0)
            + _U32.pack(len(self._metadata_indexes))
            + _U32.pack(len(self._chunk_indexes))
            + _U64.pack(self._start or 0)
            + _U64.pack(self._end or 0)
            + _U32.pack(len(counts))
            + counts
        )
        group(OP_STATISTICS, [_record(OP_STATISTICS, stats)])
        summary_offset_start = f.tell()
        for op, start, length in groups:
            f.write(_record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, start, length)))
        f.write(
            _record(
                OP_FOOTER, _U64.pack(summary_start) + _U64.pack(summary_offset_start) + _U32.pack(0)
            )
        )
        f.write(MAGIC)
        f.close()
        self.closed = True

    def abort(self) -> None:
        """Hand what is there to the OS and close without a summary."""
        if not self.closed:
            self.flush()
            self._f.close()
            self.closed = True


# ----------------------------------------------------------------------------- reading


@dataclass
class Segment:
    """A run of messages in the file: one chunk, or consecutive records outside chunks."""

    kind: str  # 'chunk' | 'loose' | 'partial'
    offset: int  # file offset of the chunk record (or first loose record)
    start: int = 0  # min log time of its messages
    end: int = 0
    compression: str = ""
    crc: int = 0
    usize: int = 0
    data_offset: int = 0  # where the (compressed) records begin
    data_length: int = 0
    loose: list = field(default_factory=list)  # loose: (log_time, channel, data_off, data_len)
    count: int = 0
    verified: bool = False  # CRC checked


def _decompress(compression: str, data: bytes, usize: int, partial=False) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        try:
            from compression import zstd
        except ImportError:
            from backports import zstd
        if partial:
            return zstd.ZstdDecompressor().decompress(data)
        return zstd.decompress(data)
    if compression == "lz4":
        import lz4.frame

        if partial:
            return lz4.frame.LZ4FrameDecompressor().decompress(data)
        return lz4.frame.decompress(data)
    raise McapFormatError(f"unsupported chunk compression {compression!r}")


@njit(cache=True)
def _le(buf, pos, nbytes):
    v = np.int64(0)
    for k in range(nbytes):
        v |= np.int64(buf[pos + k]) << np.int64(8 * k)
    return v


@njit(cache=True)
def _chunk_records(buf):
    """Walk the records of a chunk's data without a Python object per record.

    Returns (status, message rows, other rows): message rows (log_time, channel, data
    offset, data length) of every message record, other rows (opcode, body start, end) of
    every other record; status 0 if the walk reached the end, 1 if a record runs past the
    end (a cut-off or malformed chunk), 2 if a message record is too short for its header.
    """
    n = buf.shape[0]
    cap = n // 31 + 1
    msg = np.empty((cap, 4), dtype=np.int64)
    other = np.empty((n // 9 + 1, 3), dtype=np.int64)
    pos = 0
    m = 0
    k = 0
    status = 0
    while pos + 9 <= n:
        op = buf[pos]
        length = _le(buf, pos + 1, 8)
        if length < 0 or length > n - pos - 9:
            status = 1
            break
        end = pos + 9 + length
        if op == OP_MESSAGE:
            if length < 22:
                status = 2
                break
            msg[m, 0] = _le(buf, pos + 15, 8)
            msg[m, 1] = _le(buf, pos + 9, 2)
            msg[m, 2] = pos + 31
            msg[m, 3] = end - pos - 31
            m += 1
        else:
            other[k, 0] = op
            other[k, 1] = pos + 9
            other[k, 2] = end
            k += 1
        pos = end
    return status, msg[:m].copy(), other[:k].copy()


def _read_string(buf, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise McapFormatError("string runs past its record")
    return bytes(buf[pos + 4 : end]).decode(), end


def _read_map(buf, pos: int) -> tuple[dict, int]:
    (n,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise McapFormatError("map runs past its record")
    out = {}
    pos += 4
    while pos < end:
        key, pos = _read_string(buf, pos)
        value, pos = _read_string(buf, pos)
        out[key] = value
    return out, end


class McapScan:
    """Scan one MCAP file: schemas, channels, metadata records and message segments.

    ``problems`` collects (severity, text) for everything that could not be read.
    """

    def __init__(self, path):
        self.path = os.fspath(path)
        self.problems: list[tuple[str, str]] = []
        self.schemas: dict[int, tuple[str, str, str]] = {}  # id -> (name, encoding, data)
        self.channels: dict[int, dict] = {}  # id -> topic, schema_id, ...
        self.metadata: dict[str, dict] = {}
        self.segments: list[Segment] = []
        self.counts: dict[int, int] = {}
        self.out_of_order: dict[int, int] = {}
        self.duplicates: dict[int, int] = {}
        self.complete = False  # footer found
        self.library = ""
        self._last: dict[int, int] = {}
        self._file: BinaryIO | None = None
        self._mm: mmap.mmap | None = None  # the file, mapped from _open() until close()
        self._open()

    def _problem(self, severity, text):
        self.problems.append((severity, f"{os.path.basename(self.path)}: {text}"))

    def _open(self):
        f = open(self.path, "rb")  # noqa: SIM115 - closed in close()
        self._file = f
        size = os.fstat(f.fileno()).st_size
        if size == 0:
            raise McapFormatError(f"{self.path} is empty")
        mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        self._mm = mm
        if mm[:8] != MAGIC:
            raise McapFormatError(f"{self.path} is not an MCAP file (bad magic)")
        self._scan(size)

    def _map(self) -> mmap.mmap:
        """The mapped file; an error once the scan is closed."""
        if self._mm is None:
            raise ValueError(f"{self.path}: the scan is closed")
        return self._mm

    def close(self):
        if self._mm is not None:
            self._mm.close()
            self._mm = None
        if self._file is not None:
            self._file.close()
            self._file = None

    # -- scanning
    def _scan(self, size: int):
        mm = self._map()
        pos = 8
        data_end = False
        loose: Segment | None = None
        while pos < size:
            if pos + 9 > size:
                self._problem(
                    "error",
                    f"truncated: the file ends inside a record header at byte {pos} of {size}",
                )
                break
            op, length = _REC.unpack_from(mm, pos)
            end = pos + 9 + length
            if op not in _KNOWN_OPS and op < 0x80:
                self._problem("error", f"corrupt record (opcode 0x{op:02x}) at byte {pos}")
                pos = self._resync(pos + 1, size)
                loose = None
                continue
            if end > size:
                if op == OP_CHUNK:
                    self._partial_chunk(pos, size)
                self._problem(
                    "error",
                    f"truncated: record 0x{op:02x} at byte {pos} needs "
                    f"{length} bytes, the file ends {end - size} bytes short "
                    f"(everything before it was read)",
                )
                break
            try:
                if op == OP_MESSAGE:
                    if data_end:
                        pass
                    else:
                        cid, _seq, log_time, _pub = _MSG_BODY.unpack_from(mm, pos + 9)
                        if loose is None or len(loose.loose) >= 5000:
                            loose = Segment("loose", pos, start=log_time, end=log_time)
                            self.segments.append(loose)
                        loose.loose.append((log_time, cid, pos + 9 + 22, length - 22))
                        loose.start = min(loose.start, log_time)
                        loose.end = max(loose.end, log_time)
                        loose.count += 1
                        self._note(cid, log_time)
                elif op == OP_CHUNK:
                    loose = None
                    if not data_end:
                        self._chunk(pos, length)
                elif op in (OP_SCHEMA, OP_CHANNEL):
                    self._schema_or_channel(op, mm, pos + 9, end)
                elif op == OP_METADATA:
                    name, p = _read_string(mm[pos + 9 : end], 0)
                    items, _ = _read_map(mm[pos + 9 : end], p)
                    self.metadata[name] = items
                elif op == OP_HEADER:
                    try:
                        _profile, p = _read_string(mm[pos + 9 : end], 0)
                        self.library, _ = _read_string(mm[pos + 9 : end], p)
                    except McapFormatError:
                        pass
                elif op == OP_DATA_END:
                    data_end = True
                    loose = None
                elif op == OP_FOOTER:
                    if mm[end : end + 8] == MAGIC:
                        self.complete = True
                    else:
                        self._problem("warning", "footer without closing magic")
                    break
            except (struct.error, McapFormatError, UnicodeDecodeError) as exc:
                self._problem("error", f"corrupt record 0x{op:02x} at byte {pos}: {exc}")
                pos = self._resync(pos + 1, size)
                loose = None
                continue
            pos = end
        if not self.complete and not any("truncated" in p[1] for p in self.problems):
            self._problem(
                "warning",
                "no footer: the file was not closed (writer killed?); read record by record",
            )

    def _schema_or_channel(self, op, buf, start, end):
        rec = bytes(buf[start:end])
        if op == OP_SCHEMA:
            (sid,) = _U16.unpack_from(rec, 0)
            name, p = _read_string(rec, 2)
            encoding, p = _read_string(rec, p)
            (n,) = _U32.unpack_from(rec, p)
            data = rec[p + 4 : p + 4 + n].decode(errors="replace")
            if sid:
                self.schemas.setdefault(sid, (name, encoding, data))
        else:
            (cid,) = _U16.unpack_from(rec, 0)
            (sid,) = _U16.unpack_from(rec, 2)
            topic, p = _read_string(rec, 4)
            encoding, p = _read_string(rec, p)
            meta, _ = _read_map(rec, p)
            self.channels.setdefault(
                cid,
                {"topic": topic, "schema_id": sid, "message_encoding": encoding, "metadata": meta},
            )

    def _note(self, cid, log_time):
        self.counts[cid] = self.counts.get(cid, 0) + 1
        last = self._last.get(cid)
        if last is not None:
            if log_time < last:
                self.out_of_order[cid] = self.out_of_order.get(cid, 0) + 1
            elif log_time == last:
                self.duplicates[cid] = self.duplicates.get(cid, 0) + 1
        self._last[cid] = log_time

    def _chunk_header(self, pos, length):
        mm = self._map()
        start, end, usize, crc = _CHUNK_HEAD.unpack_from(mm, pos + 9)
        comp, p = _read_string(mm[pos + 9 + 28 : pos + 9 + 28 + 4 + 16], 0)
        p = pos + 9 + 28 + p
        (csize,) = _U64.unpack_from(mm, p)
        return start, end, usize, crc, comp, p + 8, csize

    def _chunk(self, pos, length):
        start, end, usize, crc, comp, doff, csize = self._chunk_header(pos, length)
        if doff + csize > pos + 9 + length:
            raise McapFormatError("chunk data runs past its record")
        seg = Segment("chunk", pos, start, end, comp, crc, usize, doff, csize)
        records = self._load(seg)
        if records is None:
            return
        self._index_records(seg, records)

    def _partial_chunk(self, pos, size):
        try:
            start, end, usize, crc, comp, doff, csize = self._chunk_header(pos, size - pos - 9)
        except (struct.error, McapFormatError, UnicodeDecodeError):
            return
        avail = max(0, min(csize, size - doff))
        seg = Segment("partial", pos, start, end, comp, 0, usize, doff, avail)
        records = self._load(seg)
        if records:
            self._index_records(seg, records)
            if seg.count:
                self._problem(
                    "warning",
                    f"salvaged {seg.count} complete messages from the cut-off chunk at byte {pos}",
                )

    def _load(self, seg: Segment):
        """Decompressed record bytes of a segment, or None (with a problem) if damaged."""
        raw = self._map()[seg.data_offset : seg.data_offset + seg.data_length]
        try:
            data = _decompress(seg.compression, raw, seg.usize, partial=seg.kind == "partial")
        except Exception as exc:  # noqa: BLE001 - any codec error means a damaged chunk
            self._problem(
                "error",
                f"chunk at byte {seg.offset} cannot be decompressed "
                f"({seg.compression}: {exc}); its messages are skipped",
            )
            return None
        if seg.kind == "chunk":
            if len(data) != seg.usize:
                self._problem(
                    "error",
                    f"chunk at byte {seg.offset}: {len(data)} bytes "
                    f"instead of {seg.usize}; its messages are skipped",
                )
                return None
            if seg.crc and not seg.verified and zlib.crc32(data) != seg.crc:
                self._problem(
                    "error",
                    f"chunk at byte {seg.offset}: CRC mismatch (corrupt "
                    f"data); its messages are skipped",
                )
                return None
            seg.verified = True  # the file is memory-mapped read-only: checked once
        return data

    def _index_records(self, seg: Segment, data):
        buf = np.frombuffer(data, dtype=np.uint8)
        status, rows, other = _chunk_records(buf)
        try:
            for op, start, rend in other:
                if op in (OP_SCHEMA, OP_CHANNEL):
                    self._schema_or_channel(int(op), data, int(start), int(rend))
        except (struct.error, McapFormatError, UnicodeDecodeError) as exc:
            self._problem(
                "error", f"chunk at byte {seg.offset} is malformed ({exc}); read up to the damage"
            )
        if status and seg.kind != "partial":
            what = (
                "a record runs past the end of its chunk"
                if status == 1
                else "a message record is shorter than its header"
            )
            self._problem(
                "error", f"chunk at byte {seg.offset} is malformed ({what}); read up to the damage"
            )
        if len(rows):
            self._note_many(rows[:, 1], rows[:, 0])
            seg.count += len(rows)
            seg.start, seg.end = int(rows[:, 0].min()), int(rows[:, 0].max())
            self.segments.append(seg)

    def _note_many(self, channels, log_times):
        """``_note`` for many messages at once (in record order)."""
        for cid in np.unique(channels):
            t = log_times[channels == cid]
            cid = int(cid)
            last = self._last.get(cid)
            if last is not None:
                t = np.concatenate(([last], t))
            d = np.diff(t)
            self.counts[cid] = self.counts.get(cid, 0) + len(t) - (last is not None)
            if (d < 0).any():
                self.out_of_order[cid] = self.out_of_order.get(cid, 0) + int((d < 0).sum())
            if (d == 0).any():
                self.duplicates[cid] = self.duplicates.get(cid, 0) + int((d == 0).sum())
            self._last[cid] = int(t[-1])

    def _resync(self, pos, size) -> int:
        """Next offset where a valid chunk record starts (or the file end)."""
        mm = self._map()
        while True:
            pos = mm.find(bytes([OP_CHUNK]), pos)
            if pos < 0 or pos + 9 + 40 > size:
                return size
            try:
                (length,) = _U64.unpack_from(mm, pos + 1)
                start, end, usize, crc, comp, doff, csize = self._chunk_header(pos, length)
                if (
                    comp in ("", "zstd", "lz4")
                    and start <= end
                    and usize < (1 << 34)
                    and doff + csize == pos + 9 + length
                    and pos + 9 + length <= size
                ):
                    self._problem("warning", f"resynchronised on the chunk at byte {pos}")
                    return pos
            except (struct.error, McapFormatError, UnicodeDecodeError):
                pass
            pos += 1

    # -- messages
    def segment_messages(self, seg: Segment) -> list[tuple[int, int, bytes]]:
        """(log_time, channel_id, data) of one segment, sorted by log time (stable)."""
        buf, lt, ch, off, ln = self.segment_index(seg)
        raw = buf.tobytes() if seg.kind != "loose" else self._map()
        return [
            (t, c, raw[o : o + n])
            for t, c, o, n in zip(lt.tolist(), ch.tolist(), off.tolist(), ln.tolist())
        ]

    def segment_index(self, seg: Segment):
        """The messages of one segment as arrays, without a Python object each.

        Returns (buffer, log_time, channel, data_offset, data_length): ``buffer`` a uint8
        array the offsets point into; the rows sorted by log time (stable); a damaged record
        ends the segment there.
        """
        if seg.kind == "loose":
            buf = np.frombuffer(self._map(), dtype=np.uint8)
            rows = np.array(
                [(t, cid, off, n) for t, cid, off, n in seg.loose], dtype=np.int64
            ).reshape(-1, 4)
        else:
            data = self._load(seg)
            if data is None:
                return np.zeros(0, dtype=np.uint8), *(np.zeros(0, dtype=np.int64),) * 4
            buf = np.frombuffer(data, dtype=np.uint8)
            _status, rows, _other = _chunk_records(buf)
        order = np.argsort(rows[:, 0], kind="stable")
        rows = rows[order]
        return buf, rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]

    def messages(self):
        """All messages of the file in log-time order: (log_time, channel_id, data)."""
        segs = sorted(self.segments, key=lambda s: (s.start, s.offset))
        heap: list = []
        seq = 0
        i = 0
        while True:
            while i < len(segs) and (not heap or segs[i].start <= heap[0][0]):
                for t, cid, data in self.segment_messages(segs[i]):
                    heapq.heappush(heap, (t, seq, cid, data))
                    seq += 1
                i += 1
            if not heap:
                return
            t, _s, cid, data = heapq.heappop(heap)
            yield t, cid, data
