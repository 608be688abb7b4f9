"""PD tension law (Section 4.3.1, Eqs 4.3-4.4) as a node; gains are live parameters."""

from __future__ import annotations

from tethered_net_sim.node_main import run_node

from .law_node import LIMIT_TUNABLES, Tunable, WinchLawNode

PD_TUNABLES = (
    Tunable("t_ref_n", "[N] reference tension T_ref of each tether", 0.0, 1000.0),
    Tunable("kp_rad_s_per_n", "[rad/(s N)] proportional gain K_p (< 0 reels in when slack)",
            -100.0, 100.0),
    Tunable("kd_rad_per_n", "[rad/N] derivative gain K_d", -100.0, 100.0),
    Tunable("pd_start_s", "[s] sim time the PD law takes over from the lead-in profile",
            0.0, 1.0e6),
    *LIMIT_TUNABLES,
)


class PDTensionNode(WinchLawNode):
    LAW = "pd"
    TUNABLES = PD_TUNABLES
    DEFAULT_SCENARIO = "pd"

    def __init__(self, **node_kwargs):
        super().__init__("pd_tension_controller", **node_kwargs)


NODE_CLASS = PDTensionNode          # what tools that start the node in-process take


def main(args=None) -> int:
    return run_node(PDTensionNode, args=args)


if __name__ == "__main__":
    raise SystemExit(main())
