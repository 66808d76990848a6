"""One rclpy session for our commands and the node: init, one node, and destroy / shutdown however
the body ends; plus a handler that sends Python ``logging`` records to the rclpy logger."""
from __future__ import annotations

import contextlib
import logging
from typing import Callable, Iterator, Optional, Union

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions


@contextlib.contextmanager
def ros_session(node: Union[str, Callable[[Context], Node]], args: Optional[list[str]] = None,
                context: Optional[Context] = None, domain_id: Optional[int] = None,
                quiet_interrupt: bool = False, signal_handlers: bool = True) -> Iterator[Node]:
    """``with ros_session("segman_call") as node: ...``: rclpy initialised (``args``: the
    command line, for ``--ros-args``), a node (a name, or a factory called with the context), and
    at the end the node destroyed and rclpy shut down, also on an exception.

    ``context``: a context of its own (several sessions in one process); default rclpy's global.
    ``quiet_interrupt``: Ctrl-C or an external shutdown ends the body quietly.
    ``signal_handlers``: False: rclpy installs none (the caller handles SIGINT and SIGTERM).
    """
    options = None if signal_handlers else SignalHandlerOptions.NO
    rclpy.init(args=args, context=context, domain_id=domain_id, signal_handler_options=options)
    made = None
    try:
        if isinstance(node, str):
            made = rclpy.create_node(node, context=context)
        else:
            made = node(context)
        yield made
    except (KeyboardInterrupt, ExternalShutdownException):
        if not quiet_interrupt:
            raise
    finally:
        if made is not None:
            made.destroy_node()
        rclpy.try_shutdown(context=context)


class RclpyLogHandler(logging.Handler):
    """Python ``logging`` records (core, worker) through the rclpy logger of their name, so a node's
    log has one format and one place."""

    _LEVELS = ((logging.ERROR, "error"), (logging.WARNING, "warning"), (logging.INFO, "info"))

    def emit(self, record: logging.LogRecord) -> None:
        try:
            logger = rclpy.logging.get_logger(record.name)
            method = next((m for level, m in self._LEVELS if record.levelno >= level), "debug")
            getattr(logger, method)(self.format(record))
        except Exception:  # logging must never break the caller
            self.handleError(record)


def forward_python_logging(level: int = logging.INFO) -> None:
    """Send the ``segman_ros`` Python loggers to rclpy (once per process)."""
    root = logging.getLogger("segman_ros")
    if not any(isinstance(h, RclpyLogHandler) for h in root.handlers):
        root.addHandler(RclpyLogHandler())
    root.setLevel(level)
