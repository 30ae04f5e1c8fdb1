"""Message types for bags, without ROS: definitions, registration and CDR decoding.

The base type store is rosbags' Jazzy store plus SlipSole's own messages, registered from
the ``.msg`` files (installed share/slipsole_msgs/msg, or the source tree), so SlipSole bags
decode even if their stored definitions are missing. Any other interface package whose
``.msg`` files are on ``AMENT_PREFIX_PATH`` is found on demand.

Per bag, definitions stored in the bag (mcap schema records, sqlite3 message_definitions)
are added: types the store lacks are registered from them; a stored definition that differs
from the installed one is kept apart and tried first (the bag may come from another version),
and if it does not fit the data, the installed one is used and the mismatch reported.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path, PurePosixPath
from typing import Literal

from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

SEPARATOR = "=" * 80

_SLIPSOLE_CACHE: dict | None = None


class DefinitionError(Exception):
    """A type has no usable definition; the message names the type."""


def normalize_type(name: str) -> str:
    """``pkg/Type`` (old style) -> ``pkg/msg/Type``; ``pkg/msg/Type`` unchanged."""
    name = name.strip()
    path = PurePosixPath(name)
    if len(path.parts) == 2:
        return f"{path.parts[0]}/msg/{path.parts[1]}"
    return name


def _msg_dirs(package: str):
    """Candidate share/<package>/msg directories (AMENT_PREFIX_PATH, then the source tree)."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            yield Path(prefix, "share", package, "msg")
    if package == "slipsole_msgs":
        yield Path(__file__).resolve().parents[2] / "slipsole_msgs" / "msg"


def slipsole_typesdict() -> dict:
    """Parsed definitions of all slipsole_msgs messages (cached)."""
    global _SLIPSOLE_CACHE
    if _SLIPSOLE_CACHE is None:
        types: dict = {}
        for d in _msg_dirs("slipsole_msgs"):
            if d.is_dir():
                for f in sorted(d.glob("*.msg")):
                    types.update(get_types_from_msg(f.read_text(), f"slipsole_msgs/msg/{f.stem}"))
                if types:
                    break
        _SLIPSOLE_CACHE = types
    return dict(_SLIPSOLE_CACHE)


def parse_definition(typename: str, encoding: str, text: str) -> dict:
    """A stored definition (ros2msg with ``MSG:`` sections, or ros2idl) -> rosbags typesdict.

    Parsed once per process for each distinct (type, encoding, text): opening many bags of
    the same graph (sweeps, the benches) does not parse the same definitions again.
    """
    return dict(_parse_definition(normalize_type(typename), encoding, text))


@functools.lru_cache(maxsize=512)
def _parse_definition(typename: str, encoding: str, text: str) -> dict:
    encoding = (encoding or "ros2msg").lower()
    if encoding in ("ros2idl", "idl", "omgidl"):
        types = {}
        if text.startswith(f"{SEPARATOR}\nIDL: "):
            for part in text.split(SEPARATOR)[1:]:
                _hdr, idl = (
                    part.split("\n", 2)[1:] if part.startswith("\n") else part.split("\n", 1)
                )
                types.update(get_types_from_idl(idl))
        else:
            types.update(get_types_from_idl(text))
        return types
    if encoding not in ("ros2msg", "msg"):
        raise DefinitionError(f"{typename}: unsupported definition encoding {encoding!r}")
    return get_types_from_msg(text, typename)


def _fields_key(fields):
    return [(f[0].lower(), f[1]) for f in fields]


def _deps(fielddefs: dict, name: str, out: set):
    """Names of all message types ``name`` refers to (recursively)."""
    if name in out or name not in fielddefs:
        return
    out.add(name)
    for _fname, desc in fielddefs[name][1]:
        for ref in _refs(desc):
            _deps(fielddefs, ref, out)


def _refs(desc):
    # desc is a nested tuple (kind, detail); message references are (Nodetype.NAME, 'pkg/msg/T')
    if isinstance(desc, tuple):
        if len(desc) == 2 and isinstance(desc[1], str) and "/" in desc[1]:
            yield desc[1]
        for item in desc:
            if isinstance(item, tuple):
                yield from _refs(item)


class TypeRegistry:
    """A type store for one bag (or one recorder): Jazzy + slipsole_msgs + what is found."""

    def __init__(self):
        self.store: Typestore = get_typestore(Stores.ROS2_JAZZY)
        self.store.register(slipsole_typesdict())
        self.alt: dict[str, Typestore] = {}  # type -> store with the bag's own definition
        self.bag_defined: set[str] = set()
        self._not_found: set[str] = set()
        self._choice: dict[str, Typestore] = {}
        self.notes: list[tuple[str, str]] = []

    # -- lookup
    def has(self, typename: str) -> bool:
        return normalize_type(typename) in self.store.fielddefs or self.ensure(typename)

    def ensure(self, typename: str) -> bool:
        """Register ``typename`` (and what it uses) from .msg files on AMENT_PREFIX_PATH."""
        typename = normalize_type(typename)
        if typename in self.store.fielddefs:
            return True
        if typename in self._not_found:
            return False
        todo = [typename]
        found: dict = {}
        while todo:
            name = todo.pop()
            if name in found or name in self.store.fielddefs:
                continue
            parts = name.split("/")
            if len(parts) != 3:
                break
            text = None
            for d in _msg_dirs(parts[0]):
                f = d / f"{parts[2]}.msg"
                if f.is_file():
                    text = f.read_text()
                    break
            if text is None:
                self._not_found.add(typename)
                return False
            typs = get_types_from_msg(text, name)
            found.update(typs)
            for _n, (_c, fields) in typs.items():
                for _fname, desc in fields:
                    todo.extend(_refs(desc))
        try:
            self.store.register(found)
        except Exception:  # noqa: BLE001
            self._not_found.add(typename)
            return False
        return typename in self.store.fielddefs

    def msgdef(self, typename: str) -> tuple[str, str]:
        """(definition text as rosbag2 stores it, rihs01 hash) from the store."""
        typename = normalize_type(typename)
        if not self.has(typename):
            raise DefinitionError(f"no definition for {typename} in the type store")
        text, _md5 = self.store.generate_msgdef(typename, ros_version=2)
        return text, self.store.hash_rihs01(typename)

    # -- definitions from a bag
    def add_bag_definition(self, typename: str, encoding: str, text: str) -> None:
        """Use a definition stored in the bag (see the module doc)."""
        typename = normalize_type(typename)
        if not text or not text.strip():
            return
        typs = parse_definition(typename, encoding, text)
        if typename not in typs:
            raise DefinitionError(f"the stored definition of {typename} does not define it")
        fielddefs = self.store.fielddefs
        conflict = [
            n
            for n in typs
            if n in fielddefs and _fields_key(fielddefs[n][1]) != _fields_key(typs[n][1])
        ]
        new = {n: v for n, v in typs.items() if n not in fielddefs}
        if conflict:
            alt = get_typestore(Stores.EMPTY)
            full = dict(typs)
            # fill what the stored definition refers to but does not define from the store
            needed: set = set()
            for n in typs:
                for _f, desc in typs[n][1]:
                    for ref in _refs(desc):
                        if ref not in full:
                            _deps(fielddefs, ref, needed)
            for n in needed:
                full.setdefault(n, fielddefs[n])
            try:
                alt.register(full)
                self.alt[typename] = alt
            except Exception as exc:  # noqa: BLE001
                self.notes.append(
                    (
                        "warning",
                        f"the definition of {typename} stored in the bag "
                        f"differs from the installed one and is unusable "
                        f"({exc}); using the installed one",
                    )
                )
        if new:
            self.store.register(new)
        self.bag_defined.add(typename)

    # -- decoding
    def can_decode(self, typename: str) -> bool:
        typename = normalize_type(typename)
        return typename in self.alt or self.has(typename)

    def decode(self, typename: str, data: bytes):
        """CDR bytes -> rosbags message object. Raises DefinitionError naming the type."""
        typename = normalize_type(typename)
        store = self._choice.get(typename)
        if store is not None:
            try:
                return store.deserialize_cdr(data, typename)
            except SerdeError as exc:
                raise DefinitionError(f"{typename}: cannot decode a message: {exc}") from None
        candidates = []
        if typename in self.alt:
            candidates.append(("the definition stored in the bag", self.alt[typename]))
        if self.has(typename):
            candidates.append(("the installed definition", self.store))
        if not candidates:
            raise DefinitionError(f"no definition for {typename} in the bag or the type store")
        errors = []
        for i, (what, store) in enumerate(candidates):
            try:
                msg = store.deserialize_cdr(data, typename)
            except (SerdeError, KeyError) as exc:
                errors.append(f"{what}: {exc}")
                continue
            self._choice[typename] = store
            if i:
                self.notes.append(
                    (
                        "warning",
                        f"the definition of {typename} stored in the bag "
                        f"does not fit its data ({errors[0]}); decoded "
                        f"with {what}",
                    )
                )
            return msg
        raise DefinitionError(f"{typename}: no definition fits the data: " + "; ".join(errors))

    def encode(self, typename: str, msg) -> bytes:
        return bytes(self.store.serialize_cdr(msg, normalize_type(typename)))

    def message_class(self, typename: str):
        typename = normalize_type(typename)
        if not self.has(typename):
            raise DefinitionError(f"no definition for {typename} in the type store")
        return self.store.types[typename]

    def first_field_is_header(self, typename: str) -> bool:
        typename = normalize_type(typename)
        if not self.has(typename):
            return False
        fields = self.store.fielddefs[typename][1]
        return (
            bool(fields)
            and fields[0][0] == "header"
            and "std_msgs/msg/Header" in list(_refs(fields[0][1]))
        )


def header_stamp_ns(data: bytes) -> int | None:
    """header.stamp of a CDR message whose first field is std_msgs/Header (little endian)."""
    if len(data) < 12:
        return None
    little = data[1] == 1
    order: Literal["little", "big"] = "little" if little else "big"
    sec = int.from_bytes(data[4:8], order, signed=True)
    nsec = int.from_bytes(data[8:12], order)
    return sec * 1_000_000_000 + nsec
