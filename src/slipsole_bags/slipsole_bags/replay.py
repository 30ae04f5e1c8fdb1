"""Replay core, without ROS: which topics under which names with which QoS, and the timing.

``Player`` republishes the messages of a ``BagReader`` through an injected ``publish(key,
data)`` with the original timing: each message is due at ``t0 + (stamp - origin) / rate`` on
the monotonic clock; the player sleeps until shortly before that and spins the rest, so the
publish lands within tens of microseconds of its due time on an idle core. Optionally it
publishes clock ticks (bag time) at a fixed rate, loops, and starts at an offset. Messages are
read ahead in a background thread, so decompression never delays a publish by much; the
interpreter's thread switch interval is shortened while playing for the same reason, and
the cyclic garbage collector is paused (a collection over a preloaded bag takes ~10 ms).
"""

from __future__ import annotations

import ctypes
import gc
import os
import queue
import sys
import threading
import time
from dataclasses import dataclass, field

from . import qos as qosmod
from .bagio import BagReader

#: Sleep until this long before a message is due, then spin (s). Zero: sleep only; with 1 us
#: timer slack a sleep ends ~50 us late, and a process that sleeps is scheduled promptly
#: (a spinning one is preempted for milliseconds on a busy machine).
SPIN_S = 0.0
#: Bags whose storage files are at most this big are read into memory before playing.
PRELOAD_BYTES = 512 * 1024 * 1024


class ReplayError(ValueError):
    """Bad replay arguments; the message says which."""


def parse_remaps(items) -> dict[str, str]:
    """['from:=to', ...] -> {from: to}; names compared without the leading slash."""
    out = {}
    for item in items or []:
        if ":=" not in item:
            raise ReplayError(f"remap {item!r}: expected from:=to")
        src, dst = item.split(":=", 1)
        if not src or not dst:
            raise ReplayError(f"remap {item!r}: expected from:=to")
        out["/" + src.lstrip("/")] = dst
    return out


@dataclass
class ReplayTopic:
    name: str  # in the bag
    out: str  # published as
    type: str
    qos: dict  # offered when publishing
    key: tuple = ()
    warnings: list = field(default_factory=list)


def plan(reader: BagReader, topics=None, remaps=None, qos_overrides=None) -> list[ReplayTopic]:
    """The topics to replay (those with messages), their published names and offered QoS."""
    remaps = remaps or {}
    qos_overrides = qos_overrides or {}
    out = []
    for t in reader.select(topics):
        if not t.message_count:
            continue
        offer, warnings = qosmod.adapt_offer_to_recorded(t.qos)
        full = "/" + t.name.lstrip("/")
        override = qos_overrides.get(t.name) or qos_overrides.get(full)
        if override:
            offer = qosmod.apply_override(offer, override)
        out.append(
            ReplayTopic(
                t.name,
                remaps.get(full, t.name),
                t.type,
                offer,
                t.key,
                [f"{t.name}: {w}" for w in warnings],
            )
        )
    unused = set(remaps) - {"/" + t.name.lstrip("/") for t in reader.topics.values()}
    for name in sorted(unused):
        reader.problem("warning", f"remap of {name}: no such topic in the bag")
    return out


def lower_timer_slack():
    """Ask Linux for 1 us timer slack (default 50 us) so sleeps end closer to their target."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(29, 1000, 0, 0, 0)  # PR_SET_TIMERSLACK, ns
    except (OSError, AttributeError):
        pass


def set_realtime(priority: int = 10) -> str | None:
    """SCHED_FIFO for the calling thread; returns an error text if not permitted."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return None
    except (AttributeError, OSError) as exc:
        return str(exc)


def percentile(values, q):
    if not values:
        return None
    s = sorted(values)
    k = min(len(s) - 1, max(0, int(round(q / 100 * (len(s) - 1)))))
    return s[k]


class Player:
    """Publish a bag's messages on time; see the module doc."""

    def __init__(
        self,
        reader: BagReader,
        topics: list[ReplayTopic],
        publish,
        *,
        rate: float = 1.0,
        start_offset_s: float = 0.0,
        loop: bool = False,
        publish_clock=None,
        clock_hz: float = 100.0,
        stop_event=None,
        on_tick=None,
        tick_period_s: float = 1.0,
        read_ahead: int = 8192,
        preload: bool | None = None,
        realtime: bool = False,
    ):
        if not rate > 0:
            raise ReplayError(f"rate must be > 0, got {rate}")
        if start_offset_s < 0:
            raise ReplayError(f"start offset must be >= 0, got {start_offset_s}")
        if publish_clock is not None and not clock_hz > 0:
            raise ReplayError(f"clock rate must be > 0 Hz, got {clock_hz}")
        self.reader = reader
        self.topics = topics
        self.publish = publish
        self.rate = rate
        self.loop = loop
        self.publish_clock = publish_clock
        self.clock_period = 1.0 / clock_hz if publish_clock is not None else None
        self.stop = stop_event or threading.Event()
        self.on_tick = on_tick
        self.tick_period_s = tick_period_s
        self.read_ahead = read_ahead
        if preload is None:
            size = 0
            for f in reader.files:
                try:
                    size += os.path.getsize(f)
                except OSError:
                    pass
            preload = size <= PRELOAD_BYTES
        self.preload = preload
        self.realtime = realtime
        self.realtime_error: str | None = None
        # (stamp_ns, (topic, type), data) of the selected messages, when preloaded
        self._preloaded: list[tuple[int, tuple[str, str], bytes]] | None = None
        start = reader.start_ns
        if start is None:
            raise ReplayError(f"bag {reader.path} has no messages")
        self.origin = start + int(start_offset_s * 1e9)
        if reader.end_ns is not None and self.origin > reader.end_ns:
            raise ReplayError(
                f"start offset {start_offset_s} s is past the end of the bag "
                f"({(reader.end_ns - start) / 1e9:.3f} s long)"
            )
        self.errors: list[float] = []  # actual - due, s
        self.late = 0  # published more than 1 ms after due
        self.max_error = 0.0
        self.publish_max = 0.0  # longest publish call, s
        self.publish_max_index = -1
        self.published = 0
        self.loops = 0
        self._t0 = 0.0
        self._next_clock: float | None = None  # monotonic time of the next clock tick

    # -- reading ahead
    def _items(self):
        names = [t.name for t in self.topics]
        keys = {t.key for t in self.topics}
        for msg in self.reader.messages(names, start_ns=self.origin):
            key = (msg.topic, msg.type)
            if key in keys:
                yield msg.stamp_ns, key, msg.data

    def _reader_thread(self, q: queue.Queue):
        try:
            for item in self._items():
                if self.stop.is_set():
                    break
                q.put(item)
        except Exception as exc:  # noqa: BLE001 - handed to the playing thread
            q.put(exc)
        q.put(None)

    def _source(self):
        """Items of one pass: from memory (preloaded) or from a read-ahead thread."""
        if self.preload:
            if self._preloaded is None:
                self._preloaded = list(self._items())
            yield from self._preloaded
            return
        q: queue.Queue = queue.Queue(maxsize=self.read_ahead)
        threading.Thread(target=self._reader_thread, args=(q,), daemon=True).start()
        while True:
            item = q.get()
            if item is None:
                return
            if isinstance(item, Exception):
                raise item
            yield item

    # -- timing
    def bag_time_ns(self, mono: float) -> int:
        return self.origin + int((mono - self._t0) * self.rate * 1e9)

    def _wait_until(self, due: float) -> bool:
        """Sleep/spin until ``due``; publish clock ticks falling before it. False if stopped."""
        mono = time.monotonic
        while True:
            if self.stop.is_set():
                return False
            next_clock = self._next_clock
            clock_first = next_clock is not None and next_clock <= due
            target = next_clock if next_clock is not None and clock_first else due
            rem = target - mono()
            if rem > SPIN_S:
                time.sleep(min(rem - SPIN_S, 0.05))
                continue

            while mono() < target:
                pass
            if clock_first:
                self.publish_clock(self.bag_time_ns(target))
                # a tick is due only when a clock is published, so clock_period is set
                assert self.clock_period is not None
                self._next_clock = target + self.clock_period
                continue
            return True

    def run(self) -> dict:
        old_switch = sys.getswitchinterval()
        sys.setswitchinterval(0.0002)
        lower_timer_slack()
        if self.preload and self._preloaded is None:
            self._preloaded = list(self._items())
        old_sched = None
        if self.realtime:
            try:
                old_sched = (os.sched_getscheduler(0), os.sched_getparam(0))
            except (AttributeError, OSError):
                pass
            self.realtime_error = set_realtime()
        # a cyclic garbage collection over the preloaded messages takes ~10 ms: none while
        # playing (reference counting still frees everything that is not a cycle)
        gc_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        gc.disable()
        last_tick = time.monotonic()
        try:
            while True:
                source = self._source()
                self._t0 = time.monotonic()
                if self.clock_period is not None:
                    self.publish_clock(self.origin)
                    self._next_clock = self._t0 + self.clock_period
                scale = 1e-9 / self.rate
                for stamp, key, data in source:
                    due = self._t0 + (stamp - self.origin) * scale
                    if not self._wait_until(due):
                        break
                    actual = time.monotonic()
                    self.publish(key, data)
                    took = time.monotonic() - actual
                    if took > self.publish_max:
                        self.publish_max = took
                        self.publish_max_index = self.published
                    err = actual - due
                    self.errors.append(err)
                    if err > 1e-3:
                        self.late += 1
                    if err > self.max_error:
                        self.max_error = err
                    self.published += 1
                    if self.on_tick is not None and actual - last_tick >= self.tick_period_s:
                        last_tick = actual
                        self.on_tick(self)
                self.loops += 1
                if not self.loop or self.stop.is_set():
                    break
        finally:
            gc.unfreeze()
            if gc_enabled:
                gc.enable()
            sys.setswitchinterval(old_switch)
            if old_sched is not None and self.realtime_error is None:
                try:
                    os.sched_setscheduler(0, *old_sched)
                except OSError:
                    pass
        return self.stats()

    def progress(self) -> dict:
        """Cheap running numbers (for diagnostics while playing; stats() sorts everything)."""
        return {
            "published": self.published,
            "loops": self.loops,
            "late_over_1ms": self.late,
            "max_error_ms": self.max_error * 1e3,
        }

    def stats(self) -> dict:
        errs = self.errors
        ms = lambda v: None if v is None else v * 1e3
        worst = sorted(range(len(errs)), key=errs.__getitem__)[-10:] if errs else []
        return {
            "published": self.published,
            "worst": [{"index": i, "error_ms": errs[i] * 1e3} for i in reversed(worst)],
            "late_over_1ms": sum(1 for e in errs if e > 1e-3),
            "publish_call_max_ms": self.publish_max * 1e3,
            "publish_call_max_index": self.publish_max_index,
            "loops": self.loops,
            "rate": self.rate,
            "timing_error_ms": {
                "p50": ms(percentile(errs, 50)),
                "p99": ms(percentile(errs, 99)),
                "max": ms(max(errs) if errs else None),
                "mean": ms(sum(errs) / len(errs) if errs else None),
            },
        }
