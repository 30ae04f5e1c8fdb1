"""Every command the README and the docs show runs exactly as written on the built workspace.

The commands are the fenced blocks tagged ``sh`` or ``bash`` in README.md, docs/*.md,
bags/README.md and src/*/README.md (other blocks are output, formats or synopses). Each block
runs as one bash script from the repository root, with the test's environment (the built
workspace's), ``set -e``: every line must succeed. An HTML comment on the line before the
fence says otherwise:

* ``<!-- doc-test: background -->``: the block runs nodes until stopped; it must come up (a
  node logs its first INFO line), still be running then, and stop cleanly on SIGINT;
* ``<!-- doc-test: skip: REASON -->``: not run here, for the reason given (the suite itself,
  the benchmark that ``make bench`` runs);
* ``<!-- doc-test: covered-by: tests/FILE.py::TEST -->``: a test of the suite runs this block's
  command exactly as written (it reads it from the doc) and checks what it produces; here the
  block is checked to be the one that test reads, not run a second time.
"""

import os
import re
import signal
import subprocess
import threading
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOCS = [
    REPO / "README.md",
    *sorted((REPO / "docs").glob("*.md")),
    REPO / "bags" / "README.md",
    *sorted(REPO.glob("src/*/README.md")),
]
FENCE = re.compile(r"^```(sh|bash)[ \t]*\n(.*?)^```", re.S | re.M)
DIRECTIVE = re.compile(
    r"<!--\s*doc-test:\s*(background|skip:\s*(.+?)|covered-by:\s*(\S+?))\s*-->\s*$"
)
STARTUP_S = 180.0  # until a node logs that it is up (imports take long on a loaded machine)
TIMEOUT_S = 900.0


def _blocks():
    for doc in DOCS:
        text = doc.read_text()
        for m in FENCE.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            before = text[: m.start()].rstrip("\n").rsplit("\n", 1)[-1]
            d = DIRECTIVE.search(before)
            if d is None:
                mode, reason = "run", None
            elif d.group(1) == "background":
                mode, reason = "background", None
            elif d.group(3) is not None:
                mode, reason = "covered", d.group(3)
            else:
                mode, reason = "skip", d.group(2)
            yield pytest.param(m.group(2), mode, reason, id=f"{doc.relative_to(REPO)}:{line}")


BLOCKS = list(_blocks())


def test_the_docs_show_commands_and_skip_few():
    assert len(BLOCKS) >= 5
    skipped = [p for p in BLOCKS if p.values[1] == "skip"]
    assert len(skipped) <= 3, [p.id for p in skipped]
    assert all(p.values[2] for p in skipped)  # each with its reason


def _covered_by(script: str, nodeid: str) -> None:
    """The block is a test's: that test exists and reads the block's command from the docs."""
    path, _, name = nodeid.partition("::")
    source = (REPO / path).read_text()
    assert re.search(rf"^def {re.escape(name)}\(", source, re.M), f"{nodeid}: no such test"
    body = source.split(f"def {name}(", 1)[1].split("\ndef ", 1)[0]
    commands = [x for x in script.splitlines() if x.strip() and not x.startswith(". scripts")]
    assert commands, script
    for command in commands:
        # the test names the command by a prefix of it (documented("...")) and runs it
        prefixes = re.findall(r'documented\("([^"]+)"', body)
        assert any(command.startswith(p) for p in prefixes), (nodeid, command, prefixes)


def _run(script, mode):
    proc = subprocess.Popen(
        ["bash", "-c", "set -euo pipefail\n" + script],
        cwd=REPO,
        env=dict(os.environ),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    if mode == "run":
        try:
            out, _ = proc.communicate(timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, _ = proc.communicate()
            pytest.fail(f"still running after {TIMEOUT_S} s:\n{out[-4000:]}")
        assert proc.returncode == 0, out[-4000:]
        return out
    # background: it must start (log its first INFO line, the node is up) and still run, then
    # stop cleanly on SIGINT
    lines = []
    started = threading.Event()

    def pump():
        for line in proc.stdout:
            lines.append(line)
            if "[INFO]" in line:
                started.set()
        started.set()  # the output ended: the process is gone

    reader = threading.Thread(target=pump, daemon=True)
    reader.start()
    started.wait(STARTUP_S)
    alive = proc.poll() is None
    os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        reader.join(10)
        pytest.fail(f"did not stop on SIGINT:\n{''.join(lines)[-4000:]}")
    reader.join(10)
    out = "".join(lines)
    assert started.is_set() and any("[INFO]" in x for x in lines), f"no INFO line:\n{out[-4000:]}"
    assert alive, f"exited early ({proc.returncode}):\n{out[-4000:]}"
    assert "Traceback" not in out, out[-4000:]
    assert proc.returncode in (0, -signal.SIGINT, 128 + signal.SIGINT), out[-4000:]
    return out


@pytest.mark.system
@pytest.mark.slow
@pytest.mark.parametrize("script, mode, reason", BLOCKS)
def test_doc_command_runs_as_written(script, mode, reason, ros_domain):
    # ros_domain: the block's nodes run in this test's own ROS_DOMAIN_ID (the block inherits
    # os.environ), never in another test's
    if mode == "skip":
        pytest.skip(reason)
    if mode == "covered":
        _covered_by(script, reason)
        return
    _run(script, mode)
