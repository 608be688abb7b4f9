"""main() of every node of the project: start, run, shut down cleanly.

A node that cannot start (bad scenario, bad parameter, unreadable recording) says why in one
line on stderr and exits with 2, without a traceback; Ctrl-C or SIGTERM ends it with 0 after
its ``destroy_node``. SIGUSR1 writes every thread's Python stack to stderr and lets the node
run on: ``tnet graph`` sends it to a node that hangs on SIGINT, so that its log says where.

Shutting down is bounded: DDS can hang for good while a node's participant is destroyed
(seen here in ``rmw_fastrtps_cpp``, in ``Node.destroy_node``, in one graph run in 10 to 30;
ros2/rclpy#456 and ros2/rmw_cyclonedds#104 are the same kind of hang). A node has written
everything it owes (reports, recordings) before it shuts down, so one whose shutdown takes
longer than `SHUTDOWN_TIMEOUT_S` says so on stderr and leaves with its exit code. That
watchdog is a Python thread, and a hang inside a C call that holds the GIL (seen on
2026-12-18: the station-keeping node, in ``destroy_node``) keeps it from ever running; so
faulthandler's C watchdog backs it up `SHUTDOWN_BACKSTOP_S` later: it writes every thread's
stack (starting with `SHUTDOWN_BACKSTOP_MARK`) and exits with 1.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
import traceback
from typing import Callable

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import uninstall_signal_handlers


SPIN_WAKE_S = 0.1       # how often `spin` looks for a stop signal, at the most
SHUTDOWN_TIMEOUT_S = 3.0
SHUTDOWN_CUT_MARK = "shutting down took more than"     # in the warning; `tnet graph` looks for it
SHUTDOWN_BACKSTOP_S = 1.0
SHUTDOWN_BACKSTOP_MARK = "Timeout ("                   # how faulthandler's timeout dump starts


class StartupError(RuntimeError):
    """The node cannot start; the text says why."""


def spin(node: Node) -> None:
    """Run the node's callbacks until SIGINT or SIGTERM (or a shut-down context).

    Not `rclpy.spin`: that leaves the stop to rclpy's signal handler waking the executor's
    wait, and in 2 of 6 graph runs on 2026-12-25 (04:13 UTC) the station-keeping node was still
    in that wait 10 s after its SIGINT, until `tnet graph` sent SIGTERM (its stack, written
    on SIGUSR1: rclpy's `_wait_for_ready_callbacks`). Here Python's own handlers take both
    signals, as the recorder's do, and a steady-clock timer wakes the wait every
    `SPIN_WAKE_S` (a sim-time one would stop with the clock), so the node stops within that
    time of the signal whatever rclpy's handler does."""
    stop: list[int] = []
    uninstall_signal_handlers()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    waker = node.create_timer(SPIN_WAKE_S, lambda: None,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while not stop and executor.context.ok():
            executor.spin_once()
    finally:
        executor.remove_node(node)
        node.destroy_timer(waker)


def run_node(factory: Callable[[], Node], body: Callable[[Node], int | None] = spin,
             args: list[str] | None = None,
             errors: tuple[type[BaseException], ...] = (StartupError,),
             **init_kwargs) -> int:
    """``factory()`` makes the node, ``body(node)`` runs it; ``errors`` end it with exit 2,
    as do arguments rcl cannot parse and a parameter the node does not have."""
    try:
        rclpy.init(args=args, **init_kwargs)
    except RCLError as err:                 # e.g. -p scenario:= (no value)
        print(f"error: bad arguments: {err}", file=sys.stderr)
        return 2
    if hasattr(signal, "SIGUSR1"):
        faulthandler.register(signal.SIGUSR1, all_threads=True)
    node = None
    code = 1                                # what an uncaught exception would give
    try:
        node = factory()
        unknown = unknown_parameters_error(node)
        if unknown is not None:
            print(f"error: {unknown}", file=sys.stderr)
            code = 2
            return code
        code = body(node) or 0
    except errors as err:
        print(f"error: {err}", file=sys.stderr)
        code = 2
    except ParameterException as err:       # e.g. duration_s:=40 where a double is declared
        print(f"error: bad parameter: {err}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except Exception:                       # printed now: a hung shutdown would lose it
        traceback.print_exc()
        code = 1
    finally:
        shut_down(node, code)
    return code


RCLError = _rclpy.RCLError


def unknown_parameters_error(node: Node) -> str | None:
    """What is wrong with the parameters given to the node (``-p NAME:=VALUE``) that it does
    not declare, or None: rclpy drops them without a word, so a misspelt one would leave the
    default running."""
    given = getattr(node, "_parameter_overrides", {})   # rclpy keeps them there
    unknown = sorted(name for name in given if not node.has_parameter(name))
    if not unknown:
        return None
    return (f"no parameter {', '.join(unknown)} (this node's: "
            f"{', '.join(sorted(node.get_parameters_by_prefix('')))})")


def shut_down(node: Node | None, code: int, timeout_s: float | None = None) -> None:
    """``destroy_node`` and ``rclpy.try_shutdown``; if they take longer than ``timeout_s``
    (default `SHUTDOWN_TIMEOUT_S`), a line on stderr and ``os._exit(code)`` (module
    docstring: the DDS hang)."""
    if timeout_s is None:
        timeout_s = SHUTDOWN_TIMEOUT_S

    def leave() -> None:
        sys.stderr.write(f"warning: {SHUTDOWN_CUT_MARK} {timeout_s} s (the DDS "
                         "participant did not finish its destruction); exiting without "
                         "waiting for it\n")
        sys.stderr.flush()
        sys.stdout.flush()
        os._exit(code)

    watchdog = threading.Timer(timeout_s, leave)
    watchdog.daemon = True
    watchdog.start()
    # the backstop needs no GIL (module docstring); it cannot keep the exit code
    sys.stderr.flush()
    faulthandler.dump_traceback_later(timeout_s + SHUTDOWN_BACKSTOP_S, exit=True,
                                      file=sys.stderr)
    try:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    finally:
        faulthandler.cancel_dump_traceback_later()
        watchdog.cancel()
