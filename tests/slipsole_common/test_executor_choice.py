"""The executor the nodes spin in (slipsole_common.rosnode.make_executor, $SLIPSOLE_EXECUTOR)."""

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

from slipsole_common.rosnode import EXECUTOR_ENV, make_executor


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def test_default_is_the_events_executor(context, monkeypatch):
    monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    ex = make_executor(context=context)
    assert not isinstance(ex, SingleThreadedExecutor)
    assert type(ex).__name__ == "EventsExecutor"
    ex.shutdown()


def test_single_threaded_executor_by_environment(context, monkeypatch):
    monkeypatch.setenv(EXECUTOR_ENV, "single")
    ex = make_executor(context=context)
    assert isinstance(ex, SingleThreadedExecutor)
    ex.shutdown()


def test_an_unknown_executor_is_a_clear_error(monkeypatch):
    monkeypatch.setenv(EXECUTOR_ENV, "multi")
    with pytest.raises(ValueError, match="SLIPSOLE_EXECUTOR='multi': one of events, single"):
        make_executor()
