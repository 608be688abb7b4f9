"""Gain-scheduled PD tension law (Section 4.3.2) as a node.

The parameters are the base gains, in force until the first scheduled stage fires; the
stages themselves come from the scenario (their gains replace these once they fire).
"""

from __future__ import annotations

from tethered_net_sim.node_main import run_node

from .law_node import WinchLawNode
from .pd_tension_node import PD_TUNABLES


class GainScheduledNode(WinchLawNode):
    LAW = "gain_scheduled"
    TUNABLES = PD_TUNABLES
    DEFAULT_SCENARIO = "gain_scheduled"

    def __init__(self, **node_kwargs):
        super().__init__("gain_scheduled_controller", **node_kwargs)


NODE_CLASS = GainScheduledNode          # what tools that start the node in-process take


def main(args=None) -> int:
    return run_node(GainScheduledNode, args=args)


if __name__ == "__main__":
    raise SystemExit(main())
