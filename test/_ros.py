"""rclpy set-ups the ROS tests share: a context on a domain id of its own, a node spinning
in a thread."""
from __future__ import annotations

import threading
from contextlib import contextmanager

import rclpy
from rclpy.executors import SingleThreadedExecutor

from tethered_net_sim.graph import DomainLease


@contextmanager
def ros_context(args: list[str] | None = None):
    """An initialised rclpy context on an exclusive domain id; shut down on exit."""
    lease = DomainLease()
    context = rclpy.Context()
    rclpy.init(args=args, context=context, domain_id=lease.domain_id)
    try:
        yield context
    finally:
        rclpy.shutdown(context=context)
        lease.release()


@contextmanager
def spinning(node):
    """``node`` spun by an executor in a thread of its own until the block ends."""
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        yield node
    finally:
        executor.shutdown()
