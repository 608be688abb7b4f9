"""Open-loop winch profile (Fig 4.4) as a node; also runs the free-drum reference (Fig 4.3),
which is the open-loop profile with one free segment."""

from __future__ import annotations

from tethered_net_sim.node_main import run_node

from .law_node import LIMIT_TUNABLES, WinchLawNode


class OpenLoopNode(WinchLawNode):
    LAW = "open_loop"
    ALSO = ("free",)
    TUNABLES = LIMIT_TUNABLES
    DEFAULT_SCENARIO = "open_loop"

    def __init__(self, **node_kwargs):
        super().__init__("open_loop_controller", **node_kwargs)


NODE_CLASS = OpenLoopNode          # what tools that start the node in-process take


def main(args=None) -> int:
    return run_node(OpenLoopNode, args=args)


if __name__ == "__main__":
    raise SystemExit(main())
