"""One parameter schema: range, unit and description on the dataclass fields (ROS-free).

Every parameter of the project is a field of a typed dataclass, declared with :func:`param`::

    @dataclass
    class Masses:
        m1: float = param(70.0, unit="kg", lo=0.0, hi=1000.0, lo_open=True,
                          desc="wearer's foot and load above the bladders (ch. 3, Fig. 3.10)")

From that one declaration come the validation (:func:`validate`, errors name the dotted field
path), the loading from a (partial, nested or dotted) mapping that refuses unknown keys
(:func:`from_dict`, :func:`overlay`), the ROS parameter descriptors
(``slipsole_common.rosnode.declare_config``) and the tables of docs/parameters.md
(:func:`entries`, :func:`markdown`).

Field types understood: ``float``, ``int``, ``bool``, ``str``, ``list[str]``, a ``(low, high)``
pair ``tuple[float, float]`` (a number is read as a fixed pair), a per-channel value
``float | list[float]`` (one number or one per channel), and nested dataclasses (sections;
dotted names ``section.field``). Range bounds apply to every number of a field (both ends of
a pair, each channel). A dataclass may add rules between its fields in a method
``cross_check(self, path)``, which :func:`validate` calls after the fields' own checks.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import typing
from dataclasses import MISSING, dataclass

__all__ = [
    "Entry",
    "ParameterError",
    "Spec",
    "check_keys",
    "entries",
    "flatten",
    "flatten_dataclass",
    "from_dict",
    "cell",
    "kind_of",
    "markdown",
    "markdown_rows",
    "overlay",
    "param",
    "params_file_section",
    "range_text",
    "spec_of",
    "unflatten",
    "validate",
]

#: Parameters every rclpy node accepts besides its own (ROS 2 Jazzy).
ROS_STANDARD_PARAMETERS = ("use_sim_time", "start_type_description_service")


class ParameterError(ValueError):
    """A parameter or scenario value is malformed or physically impossible; names the field."""

    def __init__(self, path: str, message: str):
        super().__init__(f"{path}: {message}" if path else message)
        self.path = path


@dataclass(frozen=True)
class Spec:
    """What the schema knows of one field besides its type and default."""

    unit: str = ""
    desc: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple | None = None
    nonempty: bool = False  # str: must not be empty


def param(
    default=MISSING,
    *,
    desc: str,
    unit: str = "",
    lo=None,
    hi=None,
    lo_open=False,
    hi_open=False,
    choices=None,
    nonempty=False,
    factory=None,
):
    """A dataclass field with its unit, description and allowed values.

    ``lo``/``hi`` bound every number of the field (inclusive unless ``lo_open``/``hi_open``);
    ``choices`` lists the allowed values (strings, or numbers); ``factory`` makes a mutable
    default (a list). Metadata key ``"schema"`` holds the :class:`Spec`.
    """
    spec = Spec(
        unit=unit,
        desc=desc,
        lo=lo,
        hi=hi,
        lo_open=lo_open,
        hi_open=hi_open,
        choices=None if choices is None else tuple(choices),
        nonempty=nonempty,
    )
    meta = {"schema": spec}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=meta)
    if isinstance(default, list):
        items = tuple(default)

        def copy_default() -> list:
            return list(items)

        return dataclasses.field(default_factory=copy_default, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def spec_of(f: dataclasses.Field) -> Spec:
    return f.metadata.get("schema") or Spec()


# ---------------------------------------------------------------- field types
_HINTS: dict = {}


def _fields(cls) -> list:
    """[(Field, type)] of a dataclass, type hints resolved (cached per class)."""
    out = _HINTS.get(cls)
    if out is None:
        hints = typing.get_type_hints(cls)
        out = [(f, hints[f.name]) for f in dataclasses.fields(cls)]
        _HINTS[cls] = out
    return out


def kind_of(tp) -> str:
    """float | int | bool | str | str_list | pair | per_channel | section, or other (any
    other type: passed through as given, checked by its class's ``cross_check``)."""
    if tp in (float, int, bool, str):
        return tp.__name__
    if dataclasses.is_dataclass(tp):
        return "section"
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is tuple and args in ((float, float),):
        return "pair"
    if origin is list and args == (str,):
        return "str_list"
    if args and set(args) == {float, list[float]}:
        return "per_channel"
    return "other"


_TYPE_NAMES = {
    "float": "float",
    "int": "int",
    "bool": "bool",
    "str": "string",
    "str_list": "string list",
    "pair": "[low, high]",
    "per_channel": "float or list",
    "other": "value",
}


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and type(v).__name__ != "bool_"


def _num(s: float) -> str:
    return f"{s:g}"


def range_text(spec: Spec) -> str:
    """The allowed values as text: ``(0, 1000]``, ``>= 0``, ``one of: a, b`` or ''."""
    if spec.choices is not None:
        return "one of: " + ", ".join(str(c) for c in spec.choices)
    lo, hi = spec.lo, spec.hi
    if lo is not None and hi is not None:
        return (
            ("(" if spec.lo_open else "[")
            + f"{_num(lo)}, {_num(hi)}"
            + (")" if spec.hi_open else "]")
        )
    if lo is not None:
        return (">" if spec.lo_open else ">=") + f" {_num(lo)}"
    if hi is not None:
        return ("<" if spec.hi_open else "<=") + f" {_num(hi)}"
    return ""


def _check_number(v, spec: Spec, path: str, integer: bool = False):
    if integer:
        if isinstance(v, bool) or not isinstance(v, numbers.Integral):
            raise ParameterError(path, f"must be an integer, got {v!r}")
    elif not _is_number(v) or not math.isfinite(v):
        raise ParameterError(path, f"must be a finite number, got {v!r}")
    lo, hi = spec.lo, spec.hi
    bad_lo = lo is not None and (v <= lo if spec.lo_open else v < lo)
    bad_hi = hi is not None and (v >= hi if spec.hi_open else v > hi)
    if bad_lo or bad_hi:
        unit = f" {spec.unit}" if spec.unit else ""
        rng = range_text(spec)
        rng = f"in {rng}" if rng[0] in "[(" else rng
        raise ParameterError(path, f"must be {rng}{unit}, got {v!r}")
    if spec.choices is not None and v not in spec.choices:
        raise ParameterError(path, f"must be {range_text(spec)}, got {v!r}")


def _check_value(v, kind: str, spec: Spec, path: str):
    if kind == "float":
        _check_number(v, spec, path)
    elif kind == "int":
        _check_number(v, spec, path, integer=True)
    elif kind == "bool":
        if not isinstance(v, bool):
            raise ParameterError(path, f"expected true or false, got {v!r}")
    elif kind == "str":
        if not isinstance(v, str):
            raise ParameterError(path, f"expected a string, got {v!r}")
        if spec.nonempty and not v:
            raise ParameterError(path, "must be a non-empty string")
        if spec.choices is not None and v not in spec.choices:
            raise ParameterError(
                path, f"unknown value {v!r}; expected one of {', '.join(spec.choices)}"
            )
    elif kind == "str_list":
        if not isinstance(v, (list, tuple)) or not all(isinstance(s, str) for s in v):
            raise ParameterError(path, f"expected a list of strings, got {v!r}")
    elif kind == "pair":
        if not isinstance(v, (tuple, list)) or len(v) != 2 or not all(_is_number(x) for x in v):
            raise ParameterError(path, f"expected a [low, high] pair of numbers, got {v!r}")
        a, b = v
        if not (math.isfinite(a) and math.isfinite(b)):
            raise ParameterError(path, f"must be finite, got {v!r}")
        if a > b:
            raise ParameterError(path, f"low {a} exceeds high {b}")
        _check_number(a, spec, path)
        _check_number(b, spec, path)
    elif kind == "per_channel":
        if isinstance(v, (list, tuple)) or type(v).__name__ == "ndarray":
            for i, x in enumerate(list(v)):
                _check_number(x, spec, f"{path}[{i}]")
        else:
            _check_number(v, spec, path)


def validate(obj, path: str = ""):
    """Check every field of dataclass ``obj`` (recursively) against its schema; then the
    class's ``cross_check(path)`` rules. Raises ParameterError naming the dotted path."""
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        raise ParameterError(path, f"expected a parameter dataclass, got {type(obj).__name__}")
    for f, tp in _fields(type(obj)):
        sub = f"{path}.{f.name}" if path else f.name
        v = getattr(obj, f.name)
        kind = kind_of(tp)
        if kind == "section":
            if not isinstance(v, tp):
                raise ParameterError(sub, f"expected a {tp.__name__}, got {type(v).__name__}")
            validate(v, sub)
        else:
            _check_value(v, kind, spec_of(f), sub)
    check = getattr(obj, "cross_check", None)
    if check is not None:
        check(path)
    return obj


# ---------------------------------------------------------------- mappings -> dataclasses
def _coerce(value, kind: str, path: str):
    """A value read from YAML or a ROS parameter, converted to the field's type."""
    if kind == "float":
        if isinstance(value, str):
            # PyYAML (YAML 1.1) reads 1e6 or 1.07e6 without a sign as a string
            try:
                return float(value)
            except ValueError:
                raise ParameterError(path, f"expected a number, got {value!r}") from None
        if not _is_number(value):
            raise ParameterError(path, f"expected a number, got {value!r}")
        return float(value)
    if kind == "int":
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ParameterError(path, f"expected an integer, got {value!r}")
        return int(value)
    if kind == "bool":
        if not isinstance(value, bool):
            raise ParameterError(path, f"expected true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ParameterError(path, f"expected a string, got {value!r}")
        return value
    if kind == "str_list":
        if value is None:
            return []
        if not isinstance(value, (list, tuple)) or not all(isinstance(s, str) for s in value):
            raise ParameterError(path, f"expected a list of strings, got {value!r}")
        return list(value)
    if kind == "pair":
        if _is_number(value):
            return (float(value), float(value))
        if (
            isinstance(value, (list, tuple))
            and len(value) == 2
            and all(_is_number(x) for x in value)
        ):
            return (float(value[0]), float(value[1]))
        raise ParameterError(path, f"expected a number or a [low, high] pair, got {value!r}")
    if kind == "per_channel":
        if isinstance(value, (list, tuple)):
            return [float(x) if _is_number(x) else x for x in value]  # validate names [i]
        if _is_number(value):
            return float(value)
        raise ParameterError(path, f"must be a finite number, got {value!r}")
    return value  # other: as given


def _as_nested(data):
    if isinstance(data, dict) and any(isinstance(k, str) and "." in k for k in data):
        return unflatten(data)
    return data


def overlay(obj, data, path: str = "", ignore=()):
    """Overlay a (partial, nested or dotted) mapping onto dataclass ``obj`` in place.

    Unknown keys are errors naming the field (keys in ``ignore`` are skipped); values are
    converted to the field types (an integral float for an int, a number for a pair...).
    Does not validate ranges: call :func:`validate` (or use :func:`from_dict`)."""
    if data is None:
        return obj
    if not isinstance(data, dict):
        raise ParameterError(path, f"expected a mapping, got {type(data).__name__}")
    data = _as_nested(data)
    fields = {f.name: (f, tp) for f, tp in _fields(type(obj))}
    for key, value in data.items():
        if key in ignore:
            continue
        sub = f"{path}.{key}" if path else str(key)
        if key not in fields:
            raise ParameterError(sub, f"unknown field; known: {', '.join(sorted(fields))}")
        f, tp = fields[key]
        kind = kind_of(tp)
        if kind == "section":
            overlay(getattr(obj, key), value, sub)
        else:
            object.__setattr__(obj, key, _coerce(value, kind, sub))  # frozen classes too
    return obj


def from_dict(cls_or_obj, data, path: str = "", ignore=(), check: bool = True):
    """A new instance: the defaults of a class (or a deep copy of an instance) overlaid with
    ``data`` (see :func:`overlay`), validated unless ``check`` is false."""
    import copy

    obj = cls_or_obj() if isinstance(cls_or_obj, type) else copy.deepcopy(cls_or_obj)
    overlay(obj, data, path, ignore)
    return validate(obj, path) if check else obj


# ---------------------------------------------------------------- names and tables
def flatten(d: dict, prefix: str = "") -> dict:
    """Nested dict -> dotted names, the way ROS 2 flattens params-file mappings."""
    out = {}
    for k, v in d.items():
        name = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict):
            out.update(flatten(v, name))
        else:
            out[name] = v
    return out


def unflatten(flat: dict) -> dict:
    out: dict = {}
    for k, v in flat.items():
        cur = out
        parts = str(k).split(".")
        for p in parts[:-1]:
            nxt = cur.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise ParameterError(k, f"{p} is both a value and a section")
            cur = nxt
        if isinstance(v, dict) and isinstance(cur.get(parts[-1]), dict):
            cur[parts[-1]].update(v)
        else:
            cur[parts[-1]] = v
    return out


@dataclass(frozen=True)
class Entry:
    """One leaf parameter: dotted name, current/default value, kind, and its Spec."""

    name: str
    default: object
    kind: str
    spec: Spec
    section_doc: str = ""

    @property
    def unit(self) -> str:
        return self.spec.unit

    @property
    def desc(self) -> str:
        return self.spec.desc

    @property
    def type_name(self) -> str:
        return _TYPE_NAMES[self.kind]

    @property
    def range(self) -> str:
        return range_text(self.spec)


def _doc_line(cls) -> str:
    doc = cls.__doc__ or ""
    if doc.startswith(f"{cls.__name__}("):  # the dataclass's generated signature
        return ""
    return doc.strip().split("\n\n")[0].replace("\n", " ").strip()


def entries(obj, prefix: str = "") -> list:
    """Every leaf field of dataclass instance (or class) ``obj``, recursively, as
    :class:`Entry` (name ``prefix.section.field``; default = the instance's value)."""
    if isinstance(obj, type):
        obj = from_dict(obj, {}, check=False)
    out = []
    for f, tp in _fields(type(obj)):
        name = f"{prefix}.{f.name}" if prefix else f.name
        v = getattr(obj, f.name)
        kind = kind_of(tp)
        if kind == "section":
            out.extend(entries(v, name))
        else:
            out.append(Entry(name, v, kind, spec_of(f), _doc_line(type(obj))))
    return out


def flatten_dataclass(obj, prefix: str = "") -> dict:
    """{dotted name: value} of every leaf field."""
    return {e.name: e.default for e in entries(obj, prefix)}


def check_keys(keys, known, path: str = "", extra=ROS_STANDARD_PARAMETERS):
    """Refuse any dotted key that is not a known parameter name (nor a standard one)."""
    known = set(known) | set(extra)
    for k in keys:
        if k not in known and not str(k).startswith("qos_overrides."):
            raise ParameterError(f"{path}.{k}" if path else str(k), "unknown parameter")


def params_file_section(doc, node_name: str) -> tuple[dict, dict]:
    """(the node's own ``ros__parameters``, the ``/**`` wildcard ones) of a ROS 2 params
    file, both flattened to dotted names. Sections for other nodes are left out."""
    own: dict = {}
    wild: dict = {}
    if not isinstance(doc, dict):
        raise ParameterError("params file", f"expected a mapping, got {type(doc).__name__}")
    for key, val in doc.items():
        if not isinstance(val, dict) or "ros__parameters" not in val:
            raise ParameterError(str(key), "expected a node section with ros__parameters")
        params = val["ros__parameters"] or {}
        if not isinstance(params, dict):
            raise ParameterError(f"{key}.ros__parameters", "expected a mapping")
        name = str(key).strip("/")
        if name == "**":
            wild.update(flatten(params))
        elif name == node_name or name.endswith("/" + node_name):
            own.update(flatten(params))
    return own, wild


# ---------------------------------------------------------------- docs
def cell(x) -> str:
    """A default value as written in YAML / ``-p name:=value`` (floats keep a decimal point:
    ROS parameters are typed)."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        t = f"{x:.6g}"
        return t if any(c in t for c in ".en") else t + ".0"
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(cell(v) for v in x) + "]"
    if isinstance(x, str):
        return f"`{x}`" if x else "''"
    return str(x)


def markdown_rows(rows, heading: str = "###") -> str:
    """Markdown tables of :class:`Entry` rows: the leaf fields at the top level first, then one
    table per section (heading = the dotted section name and the section's docstring)."""
    lines = []
    groups: dict = {}
    for e in rows:
        groups.setdefault(e.name.rsplit(".", 1)[0] if "." in e.name else "", []).append(e)
    for sec, group in groups.items():
        if sec:
            lines += [f"{heading} `{sec}`", ""]
            if group[0].section_doc:
                lines += [group[0].section_doc, ""]
        lines.append("| parameter | type | unit | default | range | description |")
        lines.append("|---|---|---|---|---|---|")
        for e in group:
            desc = e.desc.replace("|", "\\|")
            rng = e.range.replace("|", "\\|")
            lines.append(
                f"| `{e.name}` | {e.type_name} | {e.unit} | {cell(e.default)} | {rng} | {desc} |"
            )
        lines.append("")
    return "\n".join(lines)


def markdown(obj, prefix: str = "", heading: str = "###") -> str:
    """:func:`markdown_rows` of every leaf field of dataclass instance ``obj``."""
    return markdown_rows(entries(obj, prefix), heading)
