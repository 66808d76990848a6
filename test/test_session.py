"""ros_session: rclpy initialised for the body, the node destroyed and rclpy shut down however the
body ends (a context of its own here, so the test process's default context is untouched)."""
import logging

import pytest

pytest.importorskip("rclpy")

from rclpy.context import Context  # noqa: E402

from segman_ros import ros_env  # noqa: E402
from segman_ros.ros.session import RclpyLogHandler, forward_python_logging, ros_session  # noqa: E402


def test_a_session_ends_cleanly_and_on_an_exception():
    context = Context()
    with ros_session("segman_session_test", context=context, domain_id=ros_env.fresh_domain_id()) as node:
        assert context.ok() and node.get_name() == "segman_session_test"
    assert not context.ok()
    context = Context()
    with pytest.raises(RuntimeError):
        with ros_session(lambda ctx: __import__("rclpy").create_node("made", context=ctx), context=context,
                         domain_id=ros_env.fresh_domain_id()) as node:
            assert node.get_name() == "made"
            raise RuntimeError("boom")
    assert not context.ok()


def test_interrupts_end_quietly_when_asked():
    context = Context()
    with ros_session("segman_session_test", context=context, domain_id=ros_env.fresh_domain_id(),
                     quiet_interrupt=True):
        raise KeyboardInterrupt
    assert not context.ok()


def test_python_logging_reaches_rclpy():
    forward_python_logging()
    forward_python_logging()  # once per process, however often asked
    handlers = [h for h in logging.getLogger("segman_ros").handlers if isinstance(h, RclpyLogHandler)]
    assert len(handlers) == 1
    logging.getLogger("segman_ros.test").info("through rclpy")  # must not raise
