"""Columnar CDR decoding: a topic's messages as numpy columns, without a Python object each.

Sensor streams are fixed-layout in practice: an ``Imu`` or a ``WallStrain`` of one topic has
the same frame id, the same gauge names, the same sequence lengths in every message, so every
message has the same byte length and its numbers sit at the same offsets. This module walks
the first message of such a group with the type's definition (the same ``fielddefs`` rosbags
decodes with) to find the offset of every primitive field, and what bytes must be equal for
another message to share the layout (encapsulation header, string and sequence lengths,
string contents). Messages of the same length whose such bytes are equal are decoded
together with numpy views; the others form further groups, each walked in the same way.

Alignment follows CDR as ROS 2 writes it (XCDR1, plain): a primitive is aligned to its size
(at most 8) relative to the end of the 4-byte encapsulation header; an empty sequence of
primitives adds no alignment (as rosbags and Fast-CDR). Little and big endian are both read.

What this does not handle (wide strings, more than ``MAX_GROUPS`` distinct layouts, a
malformed message) raises ``Unsupported``; the caller then decodes that topic per message.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

MAX_GROUPS = 32

_SIZES = {
    "bool": 1,
    "byte": 1,
    "octet": 1,
    "char": 1,
    "int8": 1,
    "uint8": 1,
    "int16": 2,
    "uint16": 2,
    "int32": 4,
    "uint32": 4,
    "int64": 8,
    "uint64": 8,
    "float32": 4,
    "float64": 8,
}
_DTYPES = {
    "bool": "u1",
    "byte": "u1",
    "octet": "u1",
    "char": "u1",
    "int8": "i1",
    "uint8": "u1",
    "int16": "i2",
    "uint16": "u2",
    "int32": "i4",
    "uint32": "u4",
    "int64": "i8",
    "uint64": "u8",
    "float32": "f4",
    "float64": "f8",
}
_BASE, _NAME, _ARRAY, _SEQUENCE = 1, 2, 3, 4


class Unsupported(Exception):
    """This topic cannot be decoded column-wise (the reason says why); decode per message."""


@dataclass
class _Leaf:
    path: str
    kind: str  # 'num' | 'str' | 'strs'
    offset: int = 0
    base: str = ""
    count: int = 0  # elements (0: a scalar, -1: an empty sequence, an (n, 0) column)
    value: object = None  # str / list of str


@dataclass
class _Layout:
    leaves: list[_Leaf]
    static: np.ndarray  # bool mask of bytes that define the layout


class _Walker:
    def __init__(self, fielddefs: dict, data: bytes):
        self.fd = fielddefs
        self.data = data
        if len(data) < 4:
            raise Unsupported("message shorter than its encapsulation header")
        if data[0] != 0 or data[1] not in (0, 1):
            raise Unsupported(f"encapsulation {data[:2].hex()} is not plain CDR")
        self.little = data[1] == 1
        self.static = np.zeros(len(data), dtype=bool)
        self.static[:4] = True
        self.leaves: list[_Leaf] = []

    def _align(self, pos, size):
        a = min(size, 8)
        return 4 + ((pos - 4 + a - 1) // a) * a

    def _u32(self, pos):
        if pos + 4 > len(self.data):
            raise Unsupported("message ends inside a length field")
        self.static[pos : pos + 4] = True
        return int.from_bytes(self.data[pos : pos + 4], "little" if self.little else "big")

    def _string(self, pos):
        pos = self._align(pos, 4)
        n = self._u32(pos)
        end = pos + 4 + n
        if end > len(self.data):
            raise Unsupported("a string runs past the end of the message")
        self.static[pos:end] = True
        raw = self.data[pos + 4 : end - 1] if n else b""
        return raw.decode("utf-8", errors="replace"), end

    def message(self, typename, pos, path):
        if typename not in self.fd:
            raise Unsupported(f"no definition of {typename}")
        for fname, desc in self.fd[typename][1]:
            pos = self.field(desc, pos, f"{path}{fname}")
        return pos

    def field(self, desc, pos, path):
        kind, detail = desc[0], desc[1]
        kind = int(kind)
        if kind == _BASE:
            base = detail[0]
            if base == "string":
                value, pos = self._string(pos)
                self.leaves.append(_Leaf(path, "str", value=value))
                return pos
            return self._numbers(base, pos, path, 0)
        if kind == _NAME:
            return self.message(detail, pos, path + ".")
        if kind in (_ARRAY, _SEQUENCE):
            sub, n = detail[0], detail[1]
            if kind == _SEQUENCE:
                pos = self._align(pos, 4)
                n = self._u32(pos)
                pos += 4
            sub_kind = int(sub[0])
            if sub_kind == _BASE and sub[1][0] == "string":
                values = []
                for _ in range(n):
                    value, pos = self._string(pos)
                    values.append(value)
                self.leaves.append(_Leaf(path, "strs", value=values))
                return pos
            if sub_kind == _BASE:
                if n == 0 and kind == _SEQUENCE:
                    self.leaves.append(_Leaf(path, "num", pos, sub[1][0], -1))
                    return pos
                return self._numbers(sub[1][0], pos, path, n)
            for i in range(n):
                pos = self.field(sub, pos, f"{path}[{i}]")
            return pos
        raise Unsupported(f"field {path}: node type {kind} not handled")

    def _numbers(self, base, pos, path, count):
        if base not in _SIZES:
            raise Unsupported(f"field {path}: type {base} not handled column-wise")
        size = _SIZES[base]
        pos = self._align(pos, size)
        end = pos + size * max(count, 1)
        if end > len(self.data):
            raise Unsupported(f"field {path} runs past the end of the message")
        self.leaves.append(_Leaf(path, "num", pos, base, count))
        return end


def _layout(fielddefs, typename, data: bytes) -> tuple[_Layout, bool]:
    w = _Walker(fielddefs, data)
    end = w.message(typename, 4, "")
    if end > len(data):
        raise Unsupported("message shorter than its definition")
    return _Layout(w.leaves, w.static), w.little


class Columns:
    """A topic's messages as columns: ``num(path)`` arrays, ``text(path)`` strings.

    Paths are dotted field names (``linear_acceleration.x``, ``header.stamp.sec``); array and
    sequence fields of numbers are (n, k) columns; element i of an array of messages is
    ``field[i].sub``. ``stamp()`` is header.stamp in seconds, ``log_time`` the bag's receive
    time (ns).
    """

    def __init__(self, topic: str, typename: str, log_time: np.ndarray):
        self.topic = topic
        self.type = typename
        self.log_time = log_time
        self._num: dict[str, np.ndarray] = {}
        self._text: dict[str, object] = {}

    def __len__(self):
        return len(self.log_time)

    @property
    def paths(self) -> list[str]:
        return sorted(set(self._num) | set(self._text))

    def num(self, path: str) -> np.ndarray:
        try:
            return self._num[path]
        except KeyError:
            raise KeyError(f"{self.topic} ({self.type}) has no numeric field {path!r}") from None

    def text(self, path: str):
        """A string (or list of strings) field: one value if the same in every message, else a
        per-message list."""
        try:
            return self._text[path]
        except KeyError:
            raise KeyError(f"{self.topic} ({self.type}) has no string field {path!r}") from None

    def text_per_message(self, path: str) -> list:
        v = self.text(path)
        if isinstance(v, _PerMessage):
            return list(v)
        return [v] * len(self)

    def stamp(self) -> np.ndarray:
        """header.stamp in seconds (float64)."""
        return (
            self.num("header.stamp.sec").astype(np.float64)
            + self.num("header.stamp.nanosec").astype(np.float64) * 1e-9
        )

    def stamp_ns(self) -> np.ndarray:
        return self.num("header.stamp.sec").astype(np.int64) * 1_000_000_000 + self.num(
            "header.stamp.nanosec"
        ).astype(np.int64)

    # -- building
    @classmethod
    def from_objects(cls, topic: str, typename: str, log_time, objects: list) -> Columns:
        """The same columns from rosbags message objects (the per-message path)."""
        c = cls(topic, typename, np.asarray(log_time, dtype=np.int64))
        if not objects:
            return c
        leaves: dict[str, str] = {}
        shapes = set()
        for o in objects:  # messages with arrays of messages may differ in their paths
            found: dict[str, str] = {}
            _object_paths(o, "", found)
            key = tuple(found)
            if key not in shapes:
                shapes.add(key)
                for k, v in found.items():
                    leaves.setdefault(k, v)
        for path, kind in leaves.items():
            vals = [_get(o, path) for o in objects]
            if kind == "num":
                try:
                    if any(v is None for v in vals):
                        raise ValueError("missing in some messages")
                    c._num[path] = np.array(vals)
                except ValueError:  # ragged sequences
                    arr = np.empty(len(vals), dtype=object)
                    arr[:] = [None if v is None else np.asarray(v) for v in vals]
                    c._num[path] = arr
            else:
                vals = [list(v) if isinstance(v, (list, tuple)) else v for v in vals]
                c._text[path] = vals[0] if all(v == vals[0] for v in vals) else _PerMessage(vals)
        return c


class _PerMessage(list):
    """A string field whose value differs between messages: one value per message."""


def _is_msg(v) -> bool:
    return dataclasses.is_dataclass(v) and not isinstance(v, type)


def _object_paths(obj, prefix, out):
    for f in dataclasses.fields(obj):
        name = f.name
        if name == "__msgtype__" or (
            f.default is not dataclasses.MISSING and name != "structure_needs_at_least_one_member"
        ):
            continue  # rosbags keeps a message's constants as fields with a default
        v = getattr(obj, name)
        p = f"{prefix}{name}"
        if _is_msg(v):
            _object_paths(v, p + ".", out)
        elif isinstance(v, str):
            out[p] = "str"
        elif isinstance(v, (list, tuple)) and v and all(isinstance(x, str) for x in v):
            out[p] = "strs"
        elif isinstance(v, (list, tuple)) and v and _is_msg(v[0]):
            for i, x in enumerate(v):
                _object_paths(x, f"{p}[{i}].", out)
        elif isinstance(v, (list, tuple)) and not v:
            out[p] = "num"
        else:
            out[p] = "num"


def _get(obj, path):
    """The value at a dotted path of a message object; None where the message has none."""
    try:
        for part in path.split("."):
            if part.endswith("]"):
                name, idx = part[:-1].split("[")
                obj = getattr(obj, name)[int(idx)]
            else:
                obj = getattr(obj, part)
    except (IndexError, AttributeError):
        return None
    return obj


def _wanted(path: str, fields) -> bool:
    if fields is None:
        return True
    return any(path == f or path.startswith(f + ".") or path.startswith(f + "[") for f in fields)


def decode_columns(fielddefs: dict, topic: str, typename: str, raw, fields=None) -> Columns:
    """Decode a ``RawColumn`` (see bagio) of one topic into ``Columns``; Unsupported if not
    possible column-wise.

    ``fields``: the numeric fields wanted (dotted paths or their prefixes; None: all); only
    their bytes and those that define the layout are copied out of the payloads. String
    fields are always decoded.
    """
    n = len(raw)
    cols = Columns(topic, typename, raw.log_time)
    if n == 0:
        return cols
    lengths = raw.length
    remaining = np.arange(n)
    # (message indices, their copied columns, layout, little endian) per distinct layout
    groups: list[tuple[np.ndarray, np.ndarray, _Layout, bool]] = []
    while remaining.size:
        if len(groups) >= MAX_GROUPS:
            raise Unsupported(f"more than {MAX_GROUPS} distinct layouts")
        first = int(remaining[0])
        L = int(lengths[first])
        same_len = remaining[lengths[remaining] == L]
        layout, little = _layout(fielddefs, typename, raw.payload(first))
        layout.leaves = [lf for lf in layout.leaves if lf.kind != "num" or _wanted(lf.path, fields)]
        need = layout.static.copy()
        for lf in layout.leaves:
            if lf.kind == "num" and lf.count >= 0:
                size = _SIZES[lf.base] * max(lf.count, 1)
                need[lf.offset : lf.offset + size] = True
        colidx = np.flatnonzero(need)
        rows = raw.matrix(same_len, L, colidx)
        sidx = np.searchsorted(colidx, np.flatnonzero(layout.static))
        match = (
            np.all(rows[:, sidx] == rows[0, sidx], axis=1)
            if sidx.size
            else np.ones(len(same_len), bool)
        )
        members = same_len[match]
        for lf in layout.leaves:  # offsets into the copied columns
            if lf.kind == "num" and lf.count >= 0:
                lf.offset = int(np.searchsorted(colidx, lf.offset))
        groups.append((members, rows[match], layout, little))
        keep = np.ones(n, dtype=bool)
        keep[members] = False
        remaining = remaining[keep[remaining]]
    # per leaf: merge the groups back into message order
    first_layout = groups[0][2]
    paths = [leaf.path for leaf in first_layout.leaves]
    same_paths = all([lf.path for lf in g[2].leaves] == paths for g in groups)
    if not same_paths:
        raise Unsupported("messages of this topic differ in their structure")
    for k, path in enumerate(paths):
        leaf0 = first_layout.leaves[k]
        if leaf0.kind in ("str", "strs"):
            vals = [g[2].leaves[k].value for g in groups]
            if all(v == vals[0] for v in vals):
                cols._text[path] = vals[0]
            else:
                per: list[object] = [None] * n
                for (members, _r, _lay, _l), v in zip(groups, vals):
                    for i in members:
                        per[i] = v
                cols._text[path] = _PerMessage(per)
            continue
        shapes = {(g[2].leaves[k].base, g[2].leaves[k].count) for g in groups}
        if len(shapes) == 1:
            base, count = next(iter(shapes))
            width = max(count, 0)
            out = np.empty((n, width) if count else (n,), dtype=_DTYPES[base])
            for members, rows, lay, little in groups:
                out[members] = _extract(rows, lay.leaves[k], little)
            cols._num[path] = out.astype(bool) if base == "bool" else out
        else:
            out = np.empty(n, dtype=object)
            for members, rows, lay, little in groups:
                group_vals = _extract(rows, lay.leaves[k], little)
                for j, i in enumerate(members):
                    out[i] = group_vals[j]
            cols._num[path] = out
    return cols


def _extract(rows: np.ndarray, leaf: _Leaf, little: bool) -> np.ndarray:
    dt = np.dtype(_DTYPES[leaf.base]).newbyteorder("<" if little else ">")
    if leaf.count < 0:
        return np.zeros((rows.shape[0], 0), dtype=dt.newbyteorder("="))
    width = max(leaf.count, 1)
    block = np.ascontiguousarray(rows[:, leaf.offset : leaf.offset + dt.itemsize * width])
    vals = block.view(dt).astype(dt.newbyteorder("="))
    return vals if leaf.count else vals[:, 0]
