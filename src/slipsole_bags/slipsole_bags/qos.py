"""QoS profiles as rosbag2 stores them (``offered_qos_profiles``), without ROS.

A profile is a plain dict with the keys rosbag2 writes::

    history, depth, reliability, durability, deadline {sec, nsec}, lifespan {sec, nsec},
    liveliness, liveliness_lease_duration {sec, nsec}, avoid_ros_namespace_conventions

Policies are held as the lower-case names of rmw's ``*_to_str`` (``keep_last``,
``reliable``, ``best_effort``, ``transient_local``, ``volatile``, ``automatic``, ...), which is
how rosbag2 writes them from metadata version 9 on; versions 4-8 write the rmw enum integers,
and both are read. Writing follows rosbag2 (Jazzy, version 9): in ``metadata.yaml`` a YAML
sequence of maps, in the storage file (mcap channel metadata, sqlite3 ``topics`` table) the
same sequence dumped to a YAML string.
"""

from __future__ import annotations

import copy

import yaml

# libyaml's parser when PyYAML has it (about 10x faster; metadata.yaml and the QoS profiles
# of every topic are parsed when a bag is opened), else the pure-Python one: same results.
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def safe_load(text):
    """yaml.safe_load with the fastest safe loader available."""
    return yaml.load(text, Loader=_LOADER)


# rmw enum integers (rmw/types.h) -> names (rmw_qos_*_policy_to_str)
HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
RELIABILITY = {
    0: "system_default",
    1: "reliable",
    2: "best_effort",
    3: "unknown",
    4: "best_available",
}
DURABILITY = {
    0: "system_default",
    1: "transient_local",
    2: "volatile",
    3: "unknown",
    4: "best_available",
}
LIVELINESS = {
    0: "system_default",
    1: "automatic",
    2: "manual_by_node",
    3: "manual_by_topic",
    4: "unknown",
    5: "best_available",
}
_POLICIES = {
    "history": HISTORY,
    "reliability": RELIABILITY,
    "durability": DURABILITY,
    "liveliness": LIVELINESS,
}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")

#: RMW_DURATION_INFINITE as rosbag2 (Jazzy) writes it.
INFINITE = {"sec": 9223372036, "nsec": 854775807}
# "Infinite" as older middlewares reported it (rosbag2_storage/qos.cpp translates these too).
_FOXY_INFINITE = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF), (9223372036, 854775807)}


class QosError(ValueError):
    """offered_qos_profiles that cannot be read."""


def _policy(name: str, value) -> str:
    table = _POLICIES[name]
    if isinstance(value, bool):
        raise QosError(f"{name}: {value!r} is not a policy")
    if isinstance(value, int):
        return table.get(value, "unknown")
    if isinstance(value, str):
        text = value.strip().lower()
        if text.isdigit():
            return table.get(int(text), "unknown")
        if text in table.values():
            return text
        return "unknown"
    raise QosError(f"{name}: {value!r} is not a policy")


def _duration(name: str, value) -> dict:
    if value is None:
        return {"sec": 0, "nsec": 0}
    if not isinstance(value, dict) or "sec" not in value or "nsec" not in value:
        raise QosError(f"{name}: expected {{sec, nsec}}, got {value!r}")
    return {"sec": int(value["sec"]), "nsec": int(value["nsec"])}


def normalize_profile(item) -> dict:
    """One profile (dict as read from YAML, ints or names) -> a profile dict with names."""
    if not isinstance(item, dict):
        raise QosError(f"a QoS profile must be a mapping, got {item!r}")
    out = {
        "history": _policy("history", item.get("history", "system_default")),
        "depth": int(item.get("depth", 0) or 0),
        "reliability": _policy("reliability", item.get("reliability", "system_default")),
        "durability": _policy("durability", item.get("durability", "system_default")),
        "deadline": _duration("deadline", item.get("deadline")),
        "lifespan": _duration("lifespan", item.get("lifespan")),
        "liveliness": _policy("liveliness", item.get("liveliness", "system_default")),
        "liveliness_lease_duration": _duration(
            "liveliness_lease_duration", item.get("liveliness_lease_duration")
        ),
        "avoid_ros_namespace_conventions": bool(item.get("avoid_ros_namespace_conventions", False)),
    }
    return out


def parse_profiles(value) -> list[dict]:
    """offered_qos_profiles as stored (YAML string, list, '' or None) -> list of profile dicts.

    Raises QosError naming what is wrong.
    """
    if value is None or value == "" or value == []:
        return []
    if isinstance(value, str):
        try:
            value = safe_load(value)
        except yaml.YAMLError as exc:
            raise QosError(f"offered_qos_profiles is not valid YAML: {exc}") from None
        if value is None:
            return []
    if isinstance(value, dict):
        value = [value]
    if not isinstance(value, list):
        raise QosError(f"offered_qos_profiles must be a list of profiles, got {value!r}")
    return [normalize_profile(x) for x in value]


def dump_profiles_list(profiles: list[dict]) -> list[dict]:
    """For metadata.yaml (version 9): a YAML sequence of maps with policy names."""
    return [copy.deepcopy(p) for p in profiles]


def dump_profiles_string(profiles: list[dict]) -> str:
    """For the storage file (mcap channel metadata, sqlite3 topics table): a YAML string."""
    if not profiles:
        return ""
    return yaml.safe_dump(
        dump_profiles_list(profiles), default_flow_style=False, sort_keys=False
    ).strip()


def is_infinite(duration: dict) -> bool:
    return (duration["sec"], duration["nsec"]) in _FOXY_INFINITE


def is_default_duration(duration: dict) -> bool:
    """Zero (rmw 'unspecified') or one of the spellings of infinite."""
    return (duration["sec"] == 0 and duration["nsec"] == 0) or is_infinite(duration)


def duration_ns(duration: dict) -> int:
    return duration["sec"] * 1_000_000_000 + duration["nsec"]


def from_ns(ns: int) -> dict:
    if ns >= 9223372036854775807 or ns < 0:
        return dict(INFINITE)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def default_profile(depth: int = 10) -> dict:
    """rosbag2's default: keep_last(depth), reliable, volatile, everything else default."""
    return {
        "history": "keep_last",
        "depth": depth,
        "reliability": "reliable",
        "durability": "volatile",
        "deadline": dict(INFINITE),
        "lifespan": dict(INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


def adapt_request_to_offers(offers: list[dict], depth: int = 1000) -> tuple[dict, list[str]]:
    """The subscription QoS a recorder requests to match every publisher (as rosbag2 does).

    Reliable only if all publishers are reliable, transient local only if all are; history
    keep_last(depth). Returns (profile, warnings).
    """
    warnings: list[str] = []
    request = default_profile(depth)
    if not offers:
        return request, warnings
    reliable = sum(1 for p in offers if p["reliability"] == "reliable")
    transient = sum(1 for p in offers if p["durability"] == "transient_local")
    if reliable == len(offers):
        request["reliability"] = "reliable"
    else:
        request["reliability"] = "best_effort"
        if reliable:
            warnings.append(
                "some, but not all, publishers offer reliable: subscribing best "
                "effort so that all of them match (messages from the reliable "
                "ones may be dropped)"
            )
    if transient == len(offers):
        request["durability"] = "transient_local"
    else:
        request["durability"] = "volatile"
        if transient:
            warnings.append(
                "some, but not all, publishers offer transient local: subscribing "
                "volatile (their latched messages are not received)"
            )
    return request, warnings


def _compat_key(p: dict):
    return (
        p["reliability"],
        p["durability"],
        is_default_duration(p["deadline"]) or duration_ns(p["deadline"]),
        p["liveliness"],
        is_default_duration(p["liveliness_lease_duration"])
        or duration_ns(p["liveliness_lease_duration"]),
    )


def adapt_offer_to_recorded(offers: list[dict], depth: int = 10) -> tuple[dict, list[str]]:
    """The QoS a player offers for a topic recorded with these offers (as rosbag2 does).

    All recorded offers effectively the same (policies that affect compatibility) -> that
    offer with keep_last history; otherwise rosbag2's default with a warning.
    """
    if not offers:
        return default_profile(depth), []
    if len({_compat_key(p) for p in offers}) == 1:
        out = copy.deepcopy(offers[0])
        out["history"] = "keep_last"
        out["depth"] = max(depth, out["depth"] if offers[0]["history"] == "keep_last" else 0)
        for key, allowed in (
            ("reliability", ("reliable", "best_effort")),
            ("durability", ("volatile", "transient_local")),
            ("liveliness", ("automatic", "manual_by_topic")),
        ):
            if out[key] not in allowed:
                out[key] = default_profile()[key]
        return out, []
    return default_profile(depth), [
        "the recorded publishers offered different QoS profiles: offering the default "
        "(reliable, volatile)"
    ]


def describe(p: dict) -> str:
    """Short one-line text of a profile for humans."""
    hist = p["history"] if p["history"] != "keep_last" else f"keep_last({p['depth']})"
    parts = [p["reliability"], p["durability"], hist]
    for key in _DURATIONS:
        if not is_default_duration(p[key]):
            parts.append(f"{key}={duration_ns(p[key]) / 1e9:g}s")
    if p["liveliness"] not in ("automatic", "system_default"):
        parts.append(f"liveliness={p['liveliness']}")
    return ", ".join(parts)


def parse_overrides(text: str) -> dict[str, dict]:
    """rosbag2's --qos-profile-overrides-path YAML: {topic: {policy: value, ...}}."""
    data = safe_load(text) or {}
    if not isinstance(data, dict):
        raise QosError("QoS overrides: expected a mapping of topic names to policies")
    out = {}
    for topic, item in data.items():
        if not isinstance(item, dict):
            raise QosError(f"QoS overrides for {topic}: expected a mapping")
        unknown = set(item) - {
            "history",
            "depth",
            "reliability",
            "durability",
            "deadline",
            "lifespan",
            "liveliness",
            "liveliness_lease_duration",
            "avoid_ros_namespace_conventions",
        }
        if unknown:
            raise QosError(f"QoS overrides for {topic}: unknown keys {sorted(unknown)}")
        out[str(topic)] = item
    return out


def apply_override(profile: dict, override: dict) -> dict:
    out = copy.deepcopy(profile)
    for key, value in override.items():
        if key in _POLICIES:
            out[key] = _policy(key, value)
            if out[key] == "unknown":
                raise QosError(f"QoS override {key}: {value!r} is not a policy")
        elif key in _DURATIONS:
            out[key] = _duration(key, value)
        elif key == "depth":
            out[key] = int(value)
        else:
            out[key] = bool(value)
    return out
