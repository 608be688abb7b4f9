"""main() of every node of the project: start, run, shut down cleanly.

A node that cannot start (bad scenario, bad parameter, unreadable recording) says why in one
line on stderr and exits with 2, without a traceback; Ctrl-C or SIGTERM ends it with 0 after
its ``destroy_node``. SIGUSR1 writes every thread's Python stack to stderr and lets the node
run on: ``tnet graph`` sends it to a node that hangs on SIGINT, so that its log says where.
"""

from __future__ import annotations

import faulthandler
import signal
import sys
from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


class StartupError(RuntimeError):
    """The node cannot start; the text says why."""


def spin(node: Node) -> None:
    rclpy.spin(node)


def run_node(factory: Callable[[], Node], body: Callable[[Node], int | None] = spin,
             args: list[str] | None = None,
             errors: tuple[type[BaseException], ...] = (StartupError,),
             **init_kwargs) -> int:
    """``factory()`` makes the node, ``body(node)`` runs it; ``errors`` end it with exit 2."""
    rclpy.init(args=args, **init_kwargs)
    if hasattr(signal, "SIGUSR1"):
        faulthandler.register(signal.SIGUSR1, all_threads=True)
    node = None
    try:
        node = factory()
        return body(node) or 0
    except errors as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except ParameterException as err:       # e.g. duration_s:=40 where a double is declared
        print(f"error: bad parameter: {err}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
