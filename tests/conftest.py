"""Shared pytest fixtures and markers for the SlipSole tests (tests/<package>/ mirrors src/<package>/).

Markers (``--strict-markers``: an unknown marker is an error):

* ``system``: the test starts processes (nodes, executables). It is set automatically, at
  collection, on every test whose fixtures include a ROS domain (``ros_domain``,
  ``module_ros_domain``) or whose own source, or the source of one of its fixtures, names a
  way of starting a process (``subprocess``, ``NodeProcess``, ``Popen``). A test that starts a
  process in a way this does not see fails with an error that says so (``subprocess.Popen`` is
  guarded in every test not marked ``system``).
* ``slow``: a long test (set by hand, for tests above ~10 s); ``make test-fast`` deselects
  ``system`` and ``slow``, ``make test`` runs everything.
"""

import inspect
import re
import subprocess
import sys
from pathlib import Path

import pytest

# the shared helpers (rosutil, bagutil, recordutil) import from tests/ whatever folder a test is in
sys.path.insert(0, str(Path(__file__).resolve().parent))

from rosutil import ros_domain_env  # noqa: E402 - needs the path above

_DOMAIN_FIXTURES = {"ros_domain", "module_ros_domain"}
_STARTS_PROCESS = re.compile(r"\b(subprocess|NodeProcess|Popen)\b")


@pytest.fixture
def ros_domain():
    """A free ROS_DOMAIN_ID for one test, set in os.environ with localhost-only discovery.

    Yields the domain id (int). Nodes created in the test, and processes started
    with the whole os.environ, use it; the previous values are restored after, and a node the
    test left running is stopped (rosutil.ros_domain_env).
    """
    with ros_domain_env() as domain:
        yield domain


@pytest.fixture(scope="module")
def module_ros_domain():
    """The same as ``ros_domain`` for a module-scoped fixture (one node process shared by the
    tests of a module); every test of the module that uses it runs in that one domain."""
    with ros_domain_env() as domain:
        yield domain


_GUARD = "_no_processes_outside_system_tests"
_seen: dict = {}


def _names_a_process_start(obj) -> bool:
    key = getattr(obj, "__code__", obj)
    if key not in _seen:
        try:
            _seen[key] = bool(_STARTS_PROCESS.search(inspect.getsource(obj)))
        except (OSError, TypeError):
            _seen[key] = False
    return _seen[key]


def _starts_processes(item) -> bool:
    names = set(getattr(item, "fixturenames", ()))
    if names & _DOMAIN_FIXTURES:
        return True
    if _names_a_process_start(getattr(item, "function", None)):
        return True
    info = getattr(item, "_fixtureinfo", None)
    for defs in info.name2fixturedefs.values() if info else ():
        for fdef in defs:
            if fdef.argname == _GUARD or fdef.baseid == "":
                continue  # the guard below, or a plugin's fixture (tmp_path, monkeypatch, ...)
            if _names_a_process_start(fdef.func):
                return True
    return False


def _weight(item) -> float:
    """A test's expected cost, for ordering: slow > system > the rest."""
    if item.get_closest_marker("slow") is not None:
        return 10.0
    return 2.0 if item.get_closest_marker("system") is not None else 0.1


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker("system") is None and _starts_processes(item):
            item.add_marker(pytest.mark.system)
    # the costliest modules first, each module's tests kept together and in their order (its
    # module-scoped fixtures are set up once): with `make test`'s two xdist workers
    # (--dist loadscope) the long modules start at once and the many short tests fill the end
    module_weight: dict = {}
    for item in items:
        module_weight[item.module] = module_weight.get(item.module, 0.0) + _weight(item)
    first_seen = {m: i for i, m in enumerate(dict.fromkeys(item.module for item in items))}
    items.sort(key=lambda item: (-module_weight[item.module], first_seen[item.module]))


@pytest.fixture(autouse=True)
def _no_processes_outside_system_tests(request, monkeypatch):
    """A test not marked ``system`` may not start a process (the marker would be wrong)."""
    if request.node.get_closest_marker("system") is not None:
        yield
        return
    real_init = subprocess.Popen.__init__
    test = request.node.nodeid

    def refuse(self, *args, **kwargs):
        raise RuntimeError(
            f"{test} starts a process ({args[0] if args else kwargs.get('args')!r}) but is not "
            "marked system: use the ros_domain fixture or mark it @pytest.mark.system"
        )

    monkeypatch.setattr(subprocess.Popen, "__init__", refuse)
    try:
        yield
    finally:
        monkeypatch.setattr(subprocess.Popen, "__init__", real_init)
