"""Tether routing for the closing-mechanism configurations (thesis section 2.2, Fig 2.4).

A route is the ordered list of net nodes a tether visits after leaving the winch: rings it
slides through, then the node it is attached to. The tether is cut into particles of one
section length each (its distributed mass), laid along the stowed route.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .net_model import NetModel, nominal_node_xy

CONFIGURATIONS = ("none", "center", "single", "double")


def transverse_stability_limit_n(scenario, substeps: int | None = None) -> float | None:
    """Tension above which one XPBD projection of the tether lets its shortest transverse
    wave grow: T* = m l / (3 h^2), m and l one section's mass and length, h the substep
    (docs/model.md: stability limit), at `substeps` a step (default: the scenario's, the
    most a step takes). More iterations raise it (2: ~3.7 times), the experimental implicit
    turn removes it on straight tethers. None without a tether."""
    if scenario.configuration == "none":
        return None
    section_m = scenario.tether.section_length_m
    mass_kg = scenario.tether.linear_density_kg_m * section_m   # as simulation.py's sections
    n = scenario.simulation.substeps if substeps is None else substeps
    h = scenario.simulation.time_step_s / n
    return float(mass_kg * section_m / (3.0 * h * h))


@dataclass(frozen=True)
class TetherRoute:
    """Net nodes from the winch outwards: rings, then the attachment (last)."""
    rings: tuple[int, ...]
    attachment: int
    # nodes the tether passes between consecutive route points (for laying it out along the
    # perimeter rather than cutting corners); one tuple per leg, excluding the leg's end points
    via: tuple[tuple[int, ...], ...]


def tether_routes(configuration: str, net: NetModel, ring_count: int) -> list[TetherRoute]:
    """Routes per configuration: none, center, single (Fig 2.4a), double (Fig 2.4b).

    single: centre ring, then `ring_count` perimeter rings equally spaced from corner (0,0)
    (the first is that corner), around the whole perimeter, attached back at that corner.
    double: two tethers through the centre ring, each to a corner ring at opposite ends of one
    diagonal, around one half of the perimeter with ring_count/2 rings, attached at the other
    tether's corner ring (NOTES.md section 4).
    """
    center = net.center_node
    perim = net.perimeter_nodes
    p_total = len(perim)
    if configuration == "none":
        return []
    if configuration == "center":
        return [TetherRoute(rings=(), attachment=center, via=())]

    def route(start: int, span: int, count: int) -> TetherRoute:
        if count < 1 or count > span:
            raise ValueError(f"{count} rings do not fit on {span} perimeter nodes")
        stops = [start + int(np.floor(k * span / count + 0.5)) for k in range(count)]
        stops.append(start + span)
        rings = (center,) + tuple(int(perim[p % p_total]) for p in stops[:-1])
        via: tuple[tuple[int, ...], ...] = ((),)  # centre -> corner ring: along the diagonal
        via += tuple(tuple(int(perim[q % p_total]) for q in range(a + 1, b))
                     for a, b in zip(stops[:-1], stops[1:]))
        return TetherRoute(rings=rings, attachment=int(perim[stops[-1] % p_total]), via=via)

    if configuration == "single":
        return [route(0, p_total, ring_count)]
    if configuration == "double":
        half = p_total // 2
        return [route(0, half, ring_count // 2), route(half, half, ring_count // 2)]
    raise ValueError(f"unknown configuration {configuration!r}")


@dataclass
class TetherLayout:
    """Initial chain of one tether, attachment first, anchor (-1) last."""
    entries: list[int]          # particle index per entry; -1 for the anchor
    is_ring: list[bool]
    span_rest_m: list[float]    # rest length of span k (entries k, k+1); the anchor span last
    particle_positions_m: np.ndarray  # (n_particles, 3) for the new tether particles, in order
    route_rest_length_m: float


def lay_out_tether(route: TetherRoute, net: NetModel, mesh_m: float, fold_fraction: float,
                   anchor_m: np.ndarray, section_m: float, first_index: int) -> TetherLayout:
    """Cut the tether into sections along its stowed route.

    fold_fraction 0 ("threaded"): rest lengths are the stowed route's own, so the tether lies
    unstretched through the stowed rings and every metre the opening net needs comes off the
    winch. fold_fraction 1 ("folded"): rest lengths follow the deployed (nominal) geometry of
    the net while the positions follow the stowed one, so the stowed tether is slack like the
    stowed threads. In between, each piece's rest length is stowed + f (deployed - stowed).
    Either way the leg from the winch to the first ring is laid straight and unstretched.
    """
    n = net.nodes_per_side
    xy_nominal = nominal_node_xy(n, mesh_m)

    def nominal(node: int) -> np.ndarray:
        return np.array([xy_nominal[node, 0], xy_nominal[node, 1], 0.0])

    # route points from the winch outwards
    first = route.rings[0] if route.rings else route.attachment
    pts_now = [np.asarray(anchor_m, dtype=float), net.positions_m[first].copy()]
    kinds = ["anchor", "ring" if route.rings else "attach"]
    nodes = [-1, first]
    targets = list(route.rings[1:]) + ([route.attachment] if route.rings else [])
    for leg_index, (leg, target) in enumerate(zip(route.via, targets)):
        for v in leg:
            pts_now.append(net.positions_m[v].copy())
            nodes.append(v)
            kinds.append("via")
        pts_now.append(net.positions_m[target].copy())
        nodes.append(target)
        kinds.append("attach" if leg_index == len(targets) - 1 else "ring")
    # arc length (rest) of each piece: the winch leg as laid, the rest between stowed and
    # deployed by the fold fraction
    rest_pieces = [float(np.linalg.norm(pts_now[1] - pts_now[0]))]
    for k, (a, b) in enumerate(zip(nodes[1:-1], nodes[2:])):
        stowed = float(np.linalg.norm(pts_now[k + 2] - pts_now[k + 1]))
        deployed = float(np.linalg.norm(nominal(b) - nominal(a)))
        if fold_fraction == 1.0:
            rest_pieces.append(deployed)    # exactly, so "folded" runs are as they were
        else:
            rest_pieces.append(stowed + fold_fraction * (deployed - stowed))
    arc = np.concatenate([[0.0], np.cumsum(rest_pieces)])  # from the winch
    total = float(arc[-1])

    # fixed points (rings and attachment) at their arc positions, from the attachment end
    fixed = [(total - arc[k], nodes[k], kinds[k] == "ring") for k in range(1, len(nodes))
             if kinds[k] in ("ring", "attach")]
    fixed_u = [u for u, _, _ in fixed]

    # particles every section length from the attachment, not too close to fixed points
    u_values = []
    u = section_m
    while u < total - 0.5 * section_m:
        if min(abs(u - f) for f in fixed_u) > 0.25 * section_m:
            u_values.append(u)
        u += section_m

    def position_at(u_attach: float) -> np.ndarray:
        s = total - u_attach  # arc from the winch
        k = int(np.searchsorted(arc, s, side="right") - 1)
        k = min(max(k, 0), len(rest_pieces) - 1)
        frac = (s - arc[k]) / rest_pieces[k] if rest_pieces[k] > 0 else 0.0
        return pts_now[k] + frac * (pts_now[k + 1] - pts_now[k])

    items = [(u_f, node, ring) for u_f, node, ring in fixed]
    particle_pos = []
    for idx, u_p in enumerate(u_values):
        items.append((u_p, first_index + idx, False))
        particle_pos.append(position_at(u_p))
    items.sort(key=lambda it: it[0])
    entries = [it[1] for it in items] + [-1]
    is_ring = [it[2] for it in items] + [False]
    u_sorted = [it[0] for it in items] + [total]
    spans = [b - a for a, b in zip(u_sorted[:-1], u_sorted[1:])]
    return TetherLayout(entries=entries, is_ring=is_ring, span_rest_m=spans,
                        particle_positions_m=np.asarray(particle_pos).reshape(-1, 3),
                        route_rest_length_m=total)
