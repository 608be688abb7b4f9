"""Compiled hot loops: the XPBD net/tether/winch step and the explicit reference step.

Everything that runs once per particle per substep lives here, compiled with numba. The
plain-Python references the tests compare against are `reference.py` (explicit spring-damper
integration in numpy) and this module's own source run uncompiled (``NUMBA_DISABLE_JIT=1``),
which must give the compiled state bit for bit (test_kernels_reference). So write the
arithmetic the same for both: products, not ``** 2`` (numpy rounds a power through pow()).

Conventions
- Tension-only constraints: XPBD multipliers are <= 0; tension = -lambda / h_sub**2.
- A cable (tether) is a chain of entries from the attachment at the net (entry 0) to the winch
  anchor (entry n-1): a particle slot with zero inverse mass that the kernel moves with the
  chaser. Entries are tether particles, or net nodes that are
  either rings (the tether slides through) or the attachment. Span k joins entries k and k+1.
  Consecutive spans joined by rings form one constraint ("group"): its length is the sum of the
  span lengths, so a single multiplier, hence equal tension on both sides of every ring.
- The winch angle theta is positive reeling in; the anchor span's rest length is
  anchor_base - R * theta with R = r_w + r_t, so the reel coordinate is part of the stiff solve.
"""
from __future__ import annotations

import numpy as np
from numba import njit

# winch array layout (float64)
W_THETA = 0
W_OMEGA = 1
W_MODE = 2          # 0 free, 1 locked, 2 velocity
W_OMEGA_CMD = 3
W_TORQUE_MAX = 4
W_OMEGA_MAX = 5
W_INERTIA = 6
W_RADIUS = 7        # r_w + r_t
W_TORQUE_OUT = 8    # step-averaged torque the winch exerts (positive reels in)
W_TENSION_TORQUE = 9  # last substep's sum of tether tension * R
W_SATURATED = 10    # fraction of substeps the motor was torque-saturated
W_FREE_DAMPING = 11  # viscous bearing drag of the free drum [N m s/rad]
W_RING_STOP = 12    # rest length a tether keeps between a ring drawn up to the drum and it [m]
W_STOPPED = 13      # fraction of substeps the drum sat against that stop
WINCH_FIELDS = 14

MODE_FREE = 0
MODE_LOCKED = 1
MODE_VELOCITY = 2

# cable parameter array layout (float64)
C_EA = 0
C_DAMPING = 1       # damping coefficient of one section [N s/m] at section length
C_SECTION = 2
C_MASS = 3          # mass of one tether particle
C_SWAP = 4          # swap threshold as a fraction of the section length
C_REMOVE = 5        # reel-in removal threshold (fraction of the section length)
C_INSERT = 6        # spool-out insertion threshold (fraction of the section length)
C_RADIUS = 7        # tether radius: its sections' capsule radius for contact
C_PAYOUT_ALONG = 8  # 1: a paid-out section moves with the tether's speed along it; 0: the anchor's
C_REACTIVATE = 9    # 1: the tension-only solve also takes slack groups back in (README)
C_IMPLICIT_TURN = 10  # 1: the tension's turn of direction is taken implicitly (README)
# passes of the re-activating solve that may add groups; later passes only remove, so the
# solve ends (adding and removing can cycle where the chain folds back on itself, and a
# group added next to a run stretches its slack neighbour in turn, one per pass)
C_ADD_ROUNDS = 11
C_SPLIT = 12        # a span with more rest than this (fraction of the section length) is split
CABLE_FIELDS = 13

# return codes
OK = 0
ERR_POOL_EMPTY = 1
ERR_CHAIN_FULL = 2


def net_constraint_constants(alpha, damping, w_i, w_j, h):
    """Per-thread XPBD constants for substep h: compliance/h^2, damping factor, 1/denominator."""
    alpha_t = alpha / (h * h)
    gamma = alpha * damping / h
    denom_inv = 1.0 / ((1.0 + gamma) * (w_i + w_j) + alpha_t)
    return alpha_t, gamma, denom_inv


@njit(cache=True)
def _solve_net(x, x0, w, nc_i, nc_j, nc_rest, nc_alpha_t, nc_gamma, nc_denom_inv, nc_lam,
               reverse):
    m = nc_i.shape[0]
    for kk in range(m):
        k = kk
        if reverse:
            k = m - 1 - kk
        i = nc_i[k]
        j = nc_j[k]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        rest = nc_rest[k]
        lam = nc_lam[k]
        l2 = dx * dx + dy * dy + dz * dz
        if l2 <= rest * rest and lam == 0.0:
            continue
        length = np.sqrt(l2)
        if length < 1e-12:
            continue
        inv_l = 1.0 / length
        nx = dx * inv_l
        ny = dy * inv_l
        nz = dz * inv_l
        gamma = nc_gamma[k]
        # relative displacement along the thread during this substep (damping term)
        rel = (nx * ((x[j, 0] - x0[j, 0]) - (x[i, 0] - x0[i, 0]))
               + ny * ((x[j, 1] - x0[j, 1]) - (x[i, 1] - x0[i, 1]))
               + nz * ((x[j, 2] - x0[j, 2]) - (x[i, 2] - x0[i, 2])))
        dlam = (rest - length - nc_alpha_t[k] * lam - gamma * rel) * nc_denom_inv[k]
        new_lam = lam + dlam
        if new_lam > 0.0:
            new_lam = 0.0
        dlam = new_lam - lam
        nc_lam[k] = new_lam
        # gradient wrt x_j is +n, wrt x_i is -n
        wi = w[i] * dlam
        wj = w[j] * dlam
        x[i, 0] -= wi * nx
        x[i, 1] -= wi * ny
        x[i, 2] -= wi * nz
        x[j, 0] += wj * nx
        x[j, 1] += wj * ny
        x[j, 2] += wj * nz


@njit(cache=True)
def _cable_row(x, x0, w, ch_pt, t, i0, i1, u, has_anchor, radius, w_theta, s_rest, c, lam, ea,
               damp0, section, h):
    """(1 + gamma, diagonal, right-hand side, J W J^T) of the XPBD row of the group of entries
    i0..i1."""
    if s_rest < 1e-9:
        s_rest = 1e-9
    diag = 0.0
    rel = 0.0
    for e in range(i0, i1 + 1):
        gx = 0.0
        gy = 0.0
        gz = 0.0
        if e > i0:
            gx += u[e - 1, 0]
            gy += u[e - 1, 1]
            gz += u[e - 1, 2]
        if e < i1:
            gx -= u[e, 0]
            gy -= u[e, 1]
            gz -= u[e, 2]
        p = ch_pt[t, e]
        diag += w[p] * (gx * gx + gy * gy + gz * gz)
        rel += (gx * (x[p, 0] - x0[p, 0]) + gy * (x[p, 1] - x0[p, 1])
                + gz * (x[p, 2] - x0[p, 2]))
    if has_anchor:
        diag += radius * radius * w_theta
    alpha = s_rest / ea
    alpha_t = alpha * (1.0 / (h * h))
    gamma = alpha * damp0 * np.sqrt(section / s_rest) / h
    return 1.0 + gamma, (1.0 + gamma) * diag + alpha_t, -c - alpha_t * lam - gamma * rel, diag


@njit(cache=True, inline="always")
def _thomas_run(g_scale, g_off, g_diag, g_rhs, g_cp, g_fdl, g_dl, g_fstart, a, bnd):
    """Solve the tridiagonal rows a..bnd of one run into g_dl. The forward sweep's values of
    a row stay valid while it and the rows before it are unchanged and the sweep begins at
    the same row (g_fstart[r] == a); the sweep is taken up again after the last such row."""
    r0 = a
    while r0 < bnd and g_fstart[r0] == a:
        r0 += 1
    # r0: the first row to sweep again (the last row's g_cp depends on whether it ends the
    # run, so the last row is always swept)
    for r in range(r0, bnd + 1):
        lower = g_scale[r] * g_off[r - 1] if r > a else 0.0
        upper = g_scale[r] * g_off[r] if r < bnd else 0.0
        denom = g_diag[r]
        rhs = g_rhs[r]
        if r > a:
            denom -= lower * g_cp[r - 1]
            rhs -= lower * g_fdl[r - 1]
        g_cp[r] = upper / denom
        g_fdl[r] = rhs / denom
        g_fstart[r] = a
    # the last row ends the run: its g_cp (upper = 0) is wrong for a run that goes on past it
    g_fstart[bnd] = -1
    g_dl[bnd] = g_fdl[bnd]
    for r in range(bnd - 1, a - 1, -1):
        g_dl[r] = g_fdl[r] - g_cp[r] * g_dl[r + 1]


@njit(cache=True, inline="always")
def _add_seen(g_seen_lo, g_seen_hi, n_seen, a, bnd, m):
    """Record the groups whose tests a solve of run a..bnd changes: the run and its two
    neighbours."""
    g_seen_lo[n_seen] = a - 1 if a > 0 else 0
    g_seen_hi[n_seen] = bnd + 1 if bnd < m - 1 else m - 1
    return n_seen + 1


@njit(cache=True)
def _solve_cables(x, x0, w, ch_pt, ch_ring, ch_n, sp_rest, anchor_base, winch, w_theta, cable,
                  lam_arr, warm, work_f, work_i, work_b, u, impulse, h):
    """Solve every tether's chain of groups exactly (one linearised XPBD step per call).

    A tether is a chain: consecutive groups share one point, so the XPBD system
    ((1+gamma) J W J^T + alpha~) dlambda = -C - alpha~ lambda - gamma J dx is tridiagonal and
    the Thomas algorithm solves it in O(n). Gauss-Seidel would need O(n^2) sweeps to carry a
    pull along a 100 m tether of 0.1 m sections; this is the reason for the direct solve.
    Tension-only: groups that are slack (C <= 0, lambda == 0) are left out, splitting the chain;
    a group whose solution would push is taken out and the chain solved again. With
    cable[C_REACTIVATE] the first guess also holds the groups in `warm` (taut at the end of the
    last substep), and a slack group that the others' corrections would stretch is taken back
    in (the active set can then grow as well as shrink, for cable[C_ADD_ROUNDS] passes).
    Tethers couple to each other, to the net and through the shared winch angle by the outer
    Gauss-Seidel loop.
    work_f: (12, cap) float scratch, work_i: (6, cap) int scratch, u: (cap, 3) span directions,
    work_b: (cap, 26) scratch of the implicit turn (_implicit_turn).
    """
    ea = cable[C_EA]
    damp0 = cable[C_DAMPING]
    section = cable[C_SECTION]
    radius = winch[W_RADIUS]
    inv_h2 = 1.0 / (h * h)
    g_c = work_f[0]
    g_diag = work_f[1]
    g_off = work_f[2]
    g_rhs = work_f[3]
    g_scale = work_f[4]
    g_cp = work_f[5]
    g_dl = work_f[6]
    g_len = work_f[7]
    g_full = work_f[8]
    g_rest = work_f[9]
    g_jwj = work_f[10]
    g_fdl = work_f[11]
    reactivate = cable[C_REACTIVATE] > 0.0
    implicit_turn = cable[C_IMPLICIT_TURN] > 0.0
    add_rounds = int(cable[C_ADD_ROUNDS])
    g_start = work_i[0]
    g_end = work_i[1]
    g_dirty = work_i[2]
    g_fstart = work_i[3]
    g_seen_lo = work_i[4]
    g_seen_hi = work_i[5]
    for t in range(ch_pt.shape[0]):
        n = ch_n[t]
        if n < 2:
            continue
        # span directions
        for k in range(n - 1):
            i = ch_pt[t, k]
            j = ch_pt[t, k + 1]
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            dz = x[j, 2] - x[i, 2]
            ls = np.sqrt(dx * dx + dy * dy + dz * dz)
            g_len[k] = ls
            if ls > 1e-12:
                inv = 1.0 / ls
                u[k, 0] = dx * inv
                u[k, 1] = dy * inv
                u[k, 2] = dz * inv
            else:
                u[k, 0] = 0.0
                u[k, 1] = 0.0
                u[k, 2] = 0.0
        # groups and their rows of the tridiagonal system
        m = 0
        i0 = 0
        while i0 < n - 1:
            i1 = i0 + 1
            while i1 < n - 1 and ch_ring[t, i1]:
                i1 += 1
            g_start[m] = i0
            g_end[m] = i1
            m += 1
            i0 = i1
        for g in range(m):
            i0 = g_start[g]
            i1 = g_end[g]
            has_anchor = i1 == n - 1
            s_rest = 0.0
            length = 0.0
            for k in range(i0, i1):
                if has_anchor and k == n - 2:
                    s_rest += anchor_base[t] - radius * winch[W_THETA]
                else:
                    s_rest += sp_rest[t, k]
                length += g_len[k]
            c = length - s_rest
            g_c[g] = c
            lam = lam_arr[t, i0]
            g_rest[g] = s_rest
            if c <= 0.0 and lam == 0.0 and warm[t, i0] == 0.0:
                # slack: no row unless the re-activating solve takes it in (below)
                g_scale[g] = 0.0
                continue
            full, diag, rhs, jwj = _cable_row(x, x0, w, ch_pt, t, i0, i1, u, has_anchor, radius,
                                              w_theta, s_rest, c, lam, ea, damp0, section, h)
            # a group taken in only because it was taut a moment ago must end stretched
            g_jwj[g] = jwj if (c <= 0.0 and lam == 0.0) else 0.0
            g_full[g] = full
            g_scale[g] = full
            g_diag[g] = diag
            g_rhs[g] = rhs
        for g in range(m - 1):
            # coupling through the point shared with the next group
            b = g_end[g]
            p = ch_pt[t, b]
            g_off[g] = -w[p] * (u[b - 1, 0] * u[b, 0] + u[b - 1, 1] * u[b, 1]
                                + u[b - 1, 2] * u[b, 2])
        # Thomas algorithm over each run of active groups. A group whose solution would push
        # is taken out and the system solved again (clamping it afterwards would leave its
        # neighbours solved against a push that never happens, and inject energy). A re-solve
        # only touches the runs next to a group that changed (the "dirty" list, ascending):
        # the others' rows are unchanged, and so are their solutions and the tests of their
        # members and neighbours. A run's forward sweep is kept (g_cp, g_fdl) and taken up
        # again from the first row that changed since the sweep that began at the same row:
        # the rows before it are the same numbers, so the result is the same to the bit.
        # (Scanning every group on every pass, as this once did, cost a sixth of the tether
        # solve in a capture: a taut 90 m tether sheds a group or two a pass for 5-10 passes.)
        # every group is new: the first pass solves every run
        for g in range(m):
            g_fstart[g] = -1
            g_dirty[g] = g
        n_dirty = m
        for attempt in range(m + add_rounds + 1):
            n_seen = 0
            for k in range(n_dirty):
                r = g_dirty[k]
                if g_scale[r] == 0.0:
                    g_dl[r] = 0.0
            last_end = -1
            for k in range(n_dirty):
                r = g_dirty[k]
                for q in range(r - 1, r + 2):
                    if q == r and g_scale[r] == 0.0:
                        # a group just taken out is tested again even when no run next to
                        # it is left to solve: taken out with its neighbours (a pushing
                        # neighbour's solution made it push too), it may be stretched on
                        # its own, and then it must take tension (docs/capture.md: convergence)
                        n_seen = _add_seen(g_seen_lo, g_seen_hi, n_seen, r, r, m)
                        continue
                    if q < 0 or q >= m or q <= last_end or g_scale[q] == 0.0:
                        continue
                    a = q
                    while a > 0 and g_scale[a - 1] != 0.0:
                        a -= 1
                    bnd = q
                    while bnd < m - 1 and g_scale[bnd + 1] != 0.0:
                        bnd += 1
                    _thomas_run(g_scale, g_off, g_diag, g_rhs, g_cp, g_fdl, g_dl, g_fstart,
                                a, bnd)
                    n_seen = _add_seen(g_seen_lo, g_seen_hi, n_seen, a, bnd, m)
                    last_end = bnd
            n_dirty = 0
            prev_hi = -1
            for s in range(n_seen):
                lo_s = g_seen_lo[s]
                if lo_s <= prev_hi:
                    lo_s = prev_hi + 1
                hi_s = g_seen_hi[s]
                prev_hi = hi_s
                for g2 in range(lo_s, hi_s + 1):
                    if g_scale[g2] != 0.0:
                        slack = False
                        if g_jwj[g2] != 0.0:
                            # slack at the start and pulled back to slack by its own correction:
                            # only its damping would pull, and a slack tether pulls with nothing
                            after = g_c[g2] + g_jwj[g2] * g_dl[g2]
                            if g2 > 0:
                                after += g_off[g2 - 1] * g_dl[g2 - 1]
                            if g2 < m - 1:
                                after += g_off[g2] * g_dl[g2 + 1]
                            slack = after < 0.0
                        if slack or lam_arr[t, g_start[g2]] + g_dl[g2] > 0.0:
                            g_scale[g2] = 0.0
                            g_dirty[n_dirty] = g2
                            n_dirty += 1
                    elif reactivate and attempt < add_rounds and lam_arr[t, g_start[g2]] == 0.0:
                        # a slack group that its neighbours' corrections would stretch past its
                        # rest length takes tension; without this the active set only shrinks,
                        # and a light chain chatters (docs/capture.md: convergence). Stretches below
                        # 1e-12 m, far under the positions' rounding at 100 m, are not taken:
                        # they only creep along a slack run.
                        stretch = g_c[g2]
                        if g2 > 0:
                            stretch += g_off[g2 - 1] * g_dl[g2 - 1]
                        if g2 < m - 1:
                            stretch += g_off[g2] * g_dl[g2 + 1]
                        if stretch > 1e-12:
                            i0 = g_start[g2]
                            i1 = g_end[g2]
                            full, diag, rhs, jwj = _cable_row(x, x0, w, ch_pt, t, i0, i1, u,
                                                              i1 == n - 1, radius, w_theta,
                                                              g_rest[g2], g_c[g2], 0.0, ea,
                                                              damp0, section, h)
                            g_jwj[g2] = 0.0
                            g_full[g2] = full
                            g_scale[g2] = full
                            g_diag[g2] = diag
                            g_rhs[g2] = rhs
                            # its row is new, and so is the row before it, which is no longer
                            # the end of its run
                            g_fstart[g2] = -1
                            if g2 > 0:
                                g_fstart[g2 - 1] = -1
                            g_dirty[n_dirty] = g2
                            n_dirty += 1
            if n_dirty == 0:
                break

        # clamp to tension-only and apply
        for g in range(m):
            if g_scale[g] == 0.0:
                continue
            i0 = g_start[g]
            i1 = g_end[g]
            lam = lam_arr[t, i0]
            new_lam = lam + g_dl[g]
            if new_lam > 0.0:
                new_lam = 0.0
            dlam = new_lam - lam
            lam_arr[t, i0] = new_lam
            g_dl[g] = dlam          # what was applied, for the implicit turn below
            if dlam == 0.0:
                continue
            for e in range(i0, i1 + 1):
                gx = 0.0
                gy = 0.0
                gz = 0.0
                if e > i0:
                    gx += u[e - 1, 0]
                    gy += u[e - 1, 1]
                    gz += u[e - 1, 2]
                if e < i1:
                    gx -= u[e, 0]
                    gy -= u[e, 1]
                    gz -= u[e, 2]
                p = ch_pt[t, e]
                wp = w[p] * dlam
                x[p, 0] += wp * gx
                x[p, 1] += wp * gy
                x[p, 2] += wp * gz
            if i1 == n - 1:
                # the anchor is kinematic (w = 0): the chaser takes the reaction impulse,
                # the drum the torque
                winch[W_THETA] += w_theta * radius * dlam
                scale = dlam / h
                impulse[t, 0] += u[i1 - 1, 0] * scale
                impulse[t, 1] += u[i1 - 1, 1] * scale
                impulse[t, 2] += u[i1 - 1, 2] * scale
        if implicit_turn:
            _implicit_turn(x, w, ch_pt, t, n, m, g_start, g_end, g_scale, g_dl, g_len, u,
                           work_b)


@njit(cache=True, inline="always")
def _inverse3(a, out):
    """Inverse of a 3x3 matrix by cofactors (numba's np.linalg needs SciPy's LAPACK)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    inv_det = 1.0 / (a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02)
    out[0, 0] = c00 * inv_det
    out[1, 0] = c01 * inv_det
    out[2, 0] = c02 * inv_det
    out[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) * inv_det
    out[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) * inv_det
    out[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) * inv_det
    out[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) * inv_det
    out[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) * inv_det
    out[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) * inv_det


# the implicit turn is taken where neighbouring spans are within 60 deg of each other
# (_implicit_turn: across a sharper fold its smoothing undoes the length correction)
STRAIGHT_COS = 0.5


@njit(cache=True)
def _turn_solve(w, ch_pt, t, last, u, b, src, dst):
    """dst = (I + W K)^-1 src over the runs factored by _implicit_turn (b[:, 25] = 1 in a run,
    b[:, 24] the span's beta; entries outside the runs are copied)."""
    r = 0
    while r <= last:
        if b[r, 25] == 0.0:
            for q in range(3):
                b[r, dst + q] = b[r, src + q]
            r += 1
            continue
        a = r
        while r < last and b[r, 25] != 0.0 and b[r, 24] != 0.0:
            r += 1
        z = r                    # the run a..z
        for k in range(a, z + 1):
            v0 = b[k, src]
            v1 = b[k, src + 1]
            v2 = b[k, src + 2]
            if k > a:
                # rhs - L r'_{k-1}, L = -w beta_l P_l
                cl = w[ch_pt[t, k]] * b[k - 1, 24]
                p0 = b[k - 1, dst]
                p1 = b[k - 1, dst + 1]
                p2 = b[k - 1, dst + 2]
                dot = u[k - 1, 0] * p0 + u[k - 1, 1] * p1 + u[k - 1, 2] * p2
                v0 += cl * (p0 - u[k - 1, 0] * dot)
                v1 += cl * (p1 - u[k - 1, 1] * dot)
                v2 += cl * (p2 - u[k - 1, 2] * dot)
            b[k, dst] = b[k, 15] * v0 + b[k, 16] * v1 + b[k, 17] * v2
            b[k, dst + 1] = b[k, 18] * v0 + b[k, 19] * v1 + b[k, 20] * v2
            b[k, dst + 2] = b[k, 21] * v0 + b[k, 22] * v1 + b[k, 23] * v2
        for k in range(z - 1, a - 1, -1):
            d0 = b[k + 1, dst]
            d1 = b[k + 1, dst + 1]
            d2 = b[k + 1, dst + 2]
            b[k, dst] -= b[k, 6] * d0 + b[k, 7] * d1 + b[k, 8] * d2
            b[k, dst + 1] -= b[k, 9] * d0 + b[k, 10] * d1 + b[k, 11] * d2
            b[k, dst + 2] -= b[k, 12] * d0 + b[k, 13] * d1 + b[k, 14] * d2
        r = z + 1


@njit(cache=True)
def _implicit_turn(x, w, ch_pt, t, n, m, g_start, g_end, g_scale, g_dl, g_len, u, b):
    """Take the turn of the tension's direction implicitly in the correction just applied.

    The XPBD correction pulls each point along the span directions of the predicted
    positions. For a chain's odd-even transverse mode that is the map y' = (1 - a)(y + h v)
    with a = 4 T h^2 / (m l), which diverges once a > 4/3, i.e. once the tension passes
    m l / (3 h^2): 6.3 N for 0.188 g sections of 0.1 m at 1 ms, under the PD law's 20 N
    (docs/model.md: stability limit). Linearising the directions about the new positions
    instead gives (I + W K) D = d for the corrections D, with K the tension's geometric stiffness
    (dlambda / l) (I - u u^T) per span: block-tridiagonal along the chain, solved here
    (Thomas, 3x3 blocks). Every tether entry but the kinematic anchor takes part and the
    drum's span is left out, so the blocks sum to zero and momentum is kept. Along a straight
    chain the length corrections are unchanged to first order. Where the chain folds, the
    smoothing would also move points along the spans and undo them (the folded tether
    snapping taut ran center's free drum away), so spans that turn by more than 60 deg from
    a neighbour keep the explicit turn.
    b columns: 0-2 d, 3-5 D, 6-14 the eliminated upper block C', 15-23 the inverse of the
    eliminated diagonal block, 24 the span's beta = -dlambda / l, 25 in a run.
    """
    last = n - 2                 # entries 0..last move; n - 1 is the anchor
    if last < 0:
        return
    mat = np.empty((3, 3))
    inv = np.empty((3, 3))
    for k in range(n - 1):
        b[k, 24] = 0.0
        b[k, 25] = 0.0
    stiff = False
    for g in range(m):
        if g_scale[g] == 0.0 or g_dl[g] >= 0.0:
            continue             # only a rise in tension stiffens (and only it needs this)
        for k in range(g_start[g], g_end[g]):
            if k >= last or g_len[k] <= 1e-9:   # k = last is the drum's span
                continue
            if k > 0 and (u[k, 0] * u[k - 1, 0] + u[k, 1] * u[k - 1, 1]
                          + u[k, 2] * u[k - 1, 2]) < STRAIGHT_COS:
                continue
            if (u[k, 0] * u[k + 1, 0] + u[k, 1] * u[k + 1, 1]
                    + u[k, 2] * u[k + 1, 2]) < STRAIGHT_COS:
                continue
            b[k, 24] = -g_dl[g] / g_len[k]
            stiff = True
    if not stiff:
        return
    # the correction each entry took from this tether
    for e in range(last + 1):
        b[e, 0] = 0.0
        b[e, 1] = 0.0
        b[e, 2] = 0.0
    for g in range(m):
        if g_scale[g] == 0.0 or g_dl[g] == 0.0:
            continue
        i0 = g_start[g]
        i1 = g_end[g]
        dlam = g_dl[g]
        for e in range(i0, min(i1, last) + 1):
            wp = w[ch_pt[t, e]] * dlam
            if e > i0:
                b[e, 0] += wp * u[e - 1, 0]
                b[e, 1] += wp * u[e - 1, 1]
                b[e, 2] += wp * u[e - 1, 2]
            if e < i1:
                b[e, 0] -= wp * u[e, 0]
                b[e, 1] -= wp * u[e, 1]
                b[e, 2] -= wp * u[e, 2]
    # factor each run of entries joined by stiffened spans
    e = 0
    while e <= last:
        if e >= last or b[e, 24] == 0.0:
            e += 1
            continue
        a = e
        while e < last and b[e, 24] != 0.0:
            e += 1
        z = e                    # entries a..z, spans a..z-1
        for r in range(a, z + 1):
            b[r, 25] = 1.0
            wr = w[ch_pt[t, r]]
            bl = b[r - 1, 24] * wr if r > a else 0.0
            bu = b[r, 24] * wr if r < z else 0.0
            # D = I + bl P_l + bu P_u; minus L C'_{r-1} with L = -bl P_l
            for i in range(3):
                for j in range(3):
                    dij = 1.0 if i == j else 0.0
                    pl = (dij - u[r - 1, i] * u[r - 1, j]) if r > a else 0.0
                    pu = (dij - u[r, i] * u[r, j]) if r < z else 0.0
                    mat[i, j] = dij + bl * pl + bu * pu
            if r > a:
                for i in range(3):
                    for j in range(3):
                        acc = 0.0
                        for q in range(3):
                            dqi = 1.0 if q == i else 0.0
                            acc += (dqi - u[r - 1, i] * u[r - 1, q]) * b[r - 1, 6 + 3 * q + j]
                        mat[i, j] += bl * acc
            _inverse3(mat, inv)
            for i in range(3):
                for j in range(3):
                    b[r, 15 + 3 * i + j] = inv[i, j]
            if r < z:
                # C'_r = inv U_r, U_r = -bu P_u
                for i in range(3):
                    for j in range(3):
                        acc = 0.0
                        for q in range(3):
                            dqj = 1.0 if q == j else 0.0
                            acc += inv[i, q] * (dqj - u[r, q] * u[r, j])
                        b[r, 6 + 3 * i + j] = -bu * acc
    _turn_solve(w, ch_pt, t, last, u, b, 0, 3)
    for e in range(last + 1):
        p = ch_pt[t, e]
        if w[p] > 0.0:
            for q in range(3):
                x[p, q] += b[e, 3 + q] - b[e, q]


@njit(cache=True)
def _group_tensions(ch_ring, ch_n, lam_arr, tension_acc, inv_h2):
    """Add each group's tension to every entry of that group (for averaging)."""
    n_t = ch_ring.shape[0]
    for t in range(n_t):
        n = ch_n[t]
        i0 = 0
        while i0 < n - 1:
            i1 = i0 + 1
            while i1 < n - 1 and ch_ring[t, i1]:
                i1 += 1
            tension = -lam_arr[t, i0] * inv_h2
            for k in range(i0, i1):
                tension_acc[t, k] += tension
            i0 = i1


# target state array layout (float64): centre of mass (3), velocity (3), angular velocity (3),
# rotation world<-body (9, row-major)
T_POS = 0
T_VEL = 3
T_OMEGA = 6
T_ROT = 9
TARGET_FIELDS = 18

# contact parameter array layout (float64)
K_STIFFNESS = 0     # Kelvin-Voigt normal stiffness [N/m]
K_DAMPING = 1       # Kelvin-Voigt normal damping [N s/m]
K_FRICTION = 2      # Coulomb friction coefficient
K_SWEEP = 3         # sample spacing of the swept (anti-tunnelling) test [m]
K_BOUND = 4         # radius of the sphere about the CoM that holds every shape [m]
K_SPAN_SPACING = 5  # a tether section's capsule is tested at points about this far apart [m]
K_TETHER_FRICTION = 6  # Coulomb friction coefficient of the tether's particles and sections
K_FIRST_TETHER = 7  # first particle slot of the tether pool: particles from it on are tether
CONTACT_FIELDS = 8

# contact output array layout (float64), accumulated over the step
O_IMPULSE = 0       # impulse the net and tethers gave the target (3) [N s]
O_ANG_IMPULSE = 3   # angular impulse about the target's CoM (3) [N m s]
O_CONTACTS = 6      # contacts active in the last substep
O_NORMAL_FORCE = 7  # step-averaged sum of normal contact forces [N]
CONTACT_OUT_FIELDS = 8
# per-contact state (float64): world normal (3), world surface point (3), kept flag, normal and
# surface point in the target's frame (3 + 3); [13]: a lower bound of the point's distance from
# the target at its last test; [14]: the exact distance at the last exact test and [15:18] where
# the point then was, in the target's frame (the reference of that lower bound)
S_DIST = 13
S_REF_DIST = 14
S_REF_POS = 15
S_SPAN_AT = 18      # a section's contact point, as the fraction of the way from its first end
CONTACT_STATE_FIELDS = 19
NO_REFERENCE = -1e300       # S_REF_DIST before any exact test: bounds nothing


@njit(cache=True, inline="always")
def _shape_distance(shapes, s, qx, qy, qz):
    """Signed distance from body-frame point q to shape s and the outward normal (body frame)."""
    cx = qx - shapes[s, 1]
    cy = qy - shapes[s, 2]
    cz = qz - shapes[s, 3]
    # into the shape's frame: r^T (q - c)
    lx = shapes[s, 4] * cx + shapes[s, 7] * cy + shapes[s, 10] * cz
    ly = shapes[s, 5] * cx + shapes[s, 8] * cy + shapes[s, 11] * cz
    lz = shapes[s, 6] * cx + shapes[s, 9] * cy + shapes[s, 12] * cz
    kind = shapes[s, 0]
    nx = 0.0
    ny = 0.0
    nz = 0.0
    if kind == 0.0:  # sphere
        r = np.sqrt(lx * lx + ly * ly + lz * lz)
        dist = r - shapes[s, 13]
        if r > 1e-12:
            nx = lx / r
            ny = ly / r
            nz = lz / r
        else:
            nz = 1.0
    elif kind == 1.0:  # cylinder along its z
        rad = shapes[s, 13]
        half = shapes[s, 14]
        rr = np.sqrt(lx * lx + ly * ly)
        dr = rr - rad
        da = abs(lz) - half
        sz = 1.0 if lz >= 0.0 else -1.0
        ux = 1.0
        uy = 0.0
        if rr > 1e-12:
            ux = lx / rr
            uy = ly / rr
        if dr > 0.0 and da > 0.0:  # outside, nearest the rim
            dist = np.sqrt(dr * dr + da * da)
            nx = ux * dr / dist
            ny = uy * dr / dist
            nz = sz * da / dist
        elif dr > da:  # nearest the curved side
            dist = dr
            nx = ux
            ny = uy
        else:  # nearest a flat end
            dist = da
            nz = sz
    else:  # box
        hx = shapes[s, 13]
        hy = shapes[s, 14]
        hz = shapes[s, 15]
        dx = abs(lx) - hx
        dy = abs(ly) - hy
        dz = abs(lz) - hz
        sx = 1.0 if lx >= 0.0 else -1.0
        sy = 1.0 if ly >= 0.0 else -1.0
        sz = 1.0 if lz >= 0.0 else -1.0
        ox = dx if dx > 0.0 else 0.0
        oy = dy if dy > 0.0 else 0.0
        oz = dz if dz > 0.0 else 0.0
        out = np.sqrt(ox * ox + oy * oy + oz * oz)
        if out > 0.0:
            dist = out
            nx = sx * ox / out
            ny = sy * oy / out
            nz = sz * oz / out
        elif dx >= dy and dx >= dz:
            dist = dx
            nx = sx
        elif dy >= dz:
            dist = dy
            ny = sy
        else:
            dist = dz
            nz = sz
    # normal back to the body frame: r n
    bx = shapes[s, 4] * nx + shapes[s, 5] * ny + shapes[s, 6] * nz
    by = shapes[s, 7] * nx + shapes[s, 8] * ny + shapes[s, 9] * nz
    bz = shapes[s, 10] * nx + shapes[s, 11] * ny + shapes[s, 12] * nz
    return dist, bx, by, bz


@njit(cache=True, inline="always")
def _target_distance(shapes, tgt, ox, oy, oz, px, py, pz):
    """Signed distance from world point p to the target (union of shapes; CoM at o) and the
    outward world normal."""
    dx = px - ox
    dy = py - oy
    dz = pz - oz
    # world -> body: R^T d
    qx = tgt[T_ROT + 0] * dx + tgt[T_ROT + 3] * dy + tgt[T_ROT + 6] * dz
    qy = tgt[T_ROT + 1] * dx + tgt[T_ROT + 4] * dy + tgt[T_ROT + 7] * dz
    qz = tgt[T_ROT + 2] * dx + tgt[T_ROT + 5] * dy + tgt[T_ROT + 8] * dz
    best = 1e300
    bx = 0.0
    by = 0.0
    bz = 1.0
    for s in range(shapes.shape[0]):
        d, nx, ny, nz = _shape_distance(shapes, s, qx, qy, qz)
        if d < best:
            best = d
            bx = nx
            by = ny
            bz = nz
    wx = tgt[T_ROT + 0] * bx + tgt[T_ROT + 1] * by + tgt[T_ROT + 2] * bz
    wy = tgt[T_ROT + 3] * bx + tgt[T_ROT + 4] * by + tgt[T_ROT + 5] * bz
    wz = tgt[T_ROT + 6] * bx + tgt[T_ROT + 7] * by + tgt[T_ROT + 8] * bz
    return best, wx, wy, wz


@njit(cache=True, inline="always")
def _set_reference(state, tgt, d, rx, ry, rz):
    """Remember an exact distance d and where the point was (r from the CoM, in the world)."""
    state[S_REF_DIST] = d
    for k in range(3):
        state[S_REF_POS + k] = (tgt[T_ROT + k] * rx + tgt[T_ROT + 3 + k] * ry
                                + tgt[T_ROT + 6 + k] * rz)


@njit(cache=True, inline="always")
def _distance_lower_bound(state, tgt, rx, ry, rz):
    """A lower bound of the point's distance from the target, without a shape query.

    The target is rigid, so in its frame its signed distance field is fixed and (a minimum of
    exact distance fields) 1-Lipschitz: d(q) >= d(q_ref) - |q - q_ref| for any q, whatever
    the target and the point did since the reference test. A point whose bound clears its
    radius cannot be in contact, and the exact query it would have had changes nothing.
    """
    qx = tgt[T_ROT + 0] * rx + tgt[T_ROT + 3] * ry + tgt[T_ROT + 6] * rz - state[S_REF_POS]
    qy = tgt[T_ROT + 1] * rx + tgt[T_ROT + 4] * ry + tgt[T_ROT + 7] * rz - state[S_REF_POS + 1]
    qz = tgt[T_ROT + 2] * rx + tgt[T_ROT + 5] * ry + tgt[T_ROT + 8] * rz - state[S_REF_POS + 2]
    return state[S_REF_DIST] - np.sqrt(qx * qx + qy * qy + qz * qz)


# rounding allowance of the lower-bound skip [m] (the bound's own error is ~1e-14 m)
_BOUND_MARGIN = 1e-9


@njit(cache=True, inline="always")
def _contact_response(x, x0, w, a, b, ba, bb, radius, shapes, tgt, contact, lam_in, state,
                      out, h, t_sub, friction, persistent):
    """Kelvin-Voigt contact of one point with the target, solved implicitly (XPBD).

    The point is x_a (b == a, bb == 0: a net node, corner mass or tether particle sphere) or
    ba x_a + bb x_b (the middle of a tether section: its capsule). Constraint
    C = n.(x - p_s) - r >= 0 with compliance 1/k and damping c, so that the contact force
    lambda/h^2 is k * penetration + c * penetration rate at the end of the substep (implicit
    Kelvin-Voigt, stable at any stiffness), clamped to push only. With `friction`, Coulomb
    friction follows at the impulse level: the point's tangential motion relative to the
    surface is removed if that needs at most mu times the normal impulse (stick), otherwise
    reduced by exactly mu times the normal impulse (slide). The reaction (impulse, and angular
    impulse about the CoM) is added to `out` for the target. state[0:3] normal, state[3:6]
    surface point, kept for the iterations of one substep; with `persistent` (spheres),
    state[6] flags a contact kept across steps and state[7:13] its normal and surface point in
    the target's frame; those points are also swept against tunnelling. Returns the new
    multiplier.
    """
    wa = w[a]
    wb = w[b]
    w_eff = ba * ba * wa + bb * bb * wb
    if w_eff <= 0.0:
        return lam_in
    ox = tgt[T_POS + 0] + tgt[T_VEL + 0] * t_sub
    oy = tgt[T_POS + 1] + tgt[T_VEL + 1] * t_sub
    oz = tgt[T_POS + 2] + tgt[T_VEL + 2] * t_sub
    px = ba * x[a, 0] + bb * x[b, 0]
    py = ba * x[a, 1] + bb * x[b, 1]
    pz = ba * x[a, 2] + bb * x[b, 2]
    mx = px - (ba * x0[a, 0] + bb * x0[b, 0])
    my = py - (ba * x0[a, 1] + bb * x0[b, 1])
    mz = pz - (ba * x0[a, 2] + bb * x0[b, 2])
    rx = px - ox
    ry = py - oy
    rz = pz - oz
    lim = contact[K_BOUND] + radius + abs(mx) + abs(my) + abs(mz)
    if lam_in == 0.0:
        if rx * rx + ry * ry + rz * rz > lim * lim:
            state[6] = 0.0
            state[S_DIST] = 1e300
            return lam_in
        d, nx, ny, nz = _target_distance(shapes, tgt, ox, oy, oz, px, py, pz)
        state[S_DIST] = d
        _set_reference(state, tgt, d, rx, ry, rz)
        hit = d < radius
        sx = px - d * nx
        sy = py - d * ny
        sz = pz - d * nz
        if persistent and state[6] != 0.0:
            # a contact made earlier is kept, in the target's frame, until the point leaves
            # its half-space: a point pushed deep (or through a thin part) by a fast impact
            # is pushed back out the side it came in by. Near the surface the half-space
            # follows the closest point, so that a sliding point sees the curved surface.
            # A point that is farther outside the target than it is inside the kept plane
            # has left the body (slid off an edge, or off a curved face along its tangent)
            # and is let go: the plane is infinite, and until 2026-12-18 it held such points
            # up as far as a metre from the target. A point that went through a thin part is
            # always deeper inside the plane it came in by than it is beyond the far face.
            hx = tgt[T_ROT + 0] * state[7] + tgt[T_ROT + 1] * state[8] + tgt[T_ROT + 2] * state[9]
            hy = tgt[T_ROT + 3] * state[7] + tgt[T_ROT + 4] * state[8] + tgt[T_ROT + 5] * state[9]
            hz = tgt[T_ROT + 6] * state[7] + tgt[T_ROT + 7] * state[8] + tgt[T_ROT + 8] * state[9]
            qx = ox + tgt[T_ROT + 0] * state[10] + tgt[T_ROT + 1] * state[11] \
                + tgt[T_ROT + 2] * state[12]
            qy = oy + tgt[T_ROT + 3] * state[10] + tgt[T_ROT + 4] * state[11] \
                + tgt[T_ROT + 5] * state[12]
            qz = oz + tgt[T_ROT + 6] * state[10] + tgt[T_ROT + 7] * state[11] \
                + tgt[T_ROT + 8] * state[12]
            inside = hx * (px - qx) + hy * (py - qy) + hz * (pz - qz) - radius
            if inside < 0.0 and (hit or d - radius <= -inside):
                if not (hit and d > radius - contact[K_SWEEP]):
                    hit = True
                    nx = hx
                    ny = hy
                    nz = hz
                    sx = qx
                    sy = qy
                    sz = qz
            else:
                state[6] = 0.0
        travel = np.sqrt(mx * mx + my * my + mz * mz)
        if not hit and persistent and travel > contact[K_SWEEP]:
            # a fast point may have jumped into or through a thin part: sample its path and
            # take the first sample inside (no tunnelling)
            n_samples = int(travel / contact[K_SWEEP]) + 1
            for k in range(1, n_samples):
                f = k / n_samples - 1.0
                qx = px + f * mx
                qy = py + f * my
                qz = pz + f * mz
                d, nx, ny, nz = _target_distance(shapes, tgt, ox, oy, oz, qx, qy, qz)
                if d < radius:
                    hit = True
                    sx = qx - d * nx
                    sy = qy - d * ny
                    sz = qz - d * nz
                    break
        if not hit:
            return lam_in
        state[0] = nx
        state[1] = ny
        state[2] = nz
        state[3] = sx
        state[4] = sy
        state[5] = sz
        if persistent:
            # remember the half-space in the target's frame: R^T n, R^T (s - o)
            state[6] = 1.0
            ex = sx - ox
            ey = sy - oy
            ez = sz - oz
            for r in range(3):
                state[7 + r] = (tgt[T_ROT + r] * nx + tgt[T_ROT + 3 + r] * ny
                                + tgt[T_ROT + 6 + r] * nz)
                state[10 + r] = (tgt[T_ROT + r] * ex + tgt[T_ROT + 3 + r] * ey
                                 + tgt[T_ROT + 6 + r] * ez)
    nx = state[0]
    ny = state[1]
    nz = state[2]
    sx = state[3]
    sy = state[4]
    sz = state[5]
    c = nx * (px - sx) + ny * (py - sy) + nz * (pz - sz) - radius
    lam = lam_in
    if c >= 0.0 and lam == 0.0:
        return lam
    # velocity of the target's surface at the contact point
    ax = sx - ox
    ay = sy - oy
    az = sz - oz
    vsx = tgt[T_VEL + 0] + tgt[T_OMEGA + 1] * az - tgt[T_OMEGA + 2] * ay
    vsy = tgt[T_VEL + 1] + tgt[T_OMEGA + 2] * ax - tgt[T_OMEGA + 0] * az
    vsz = tgt[T_VEL + 2] + tgt[T_OMEGA + 0] * ay - tgt[T_OMEGA + 1] * ax
    k_n = contact[K_STIFFNESS]
    alpha_t = 1.0 / (k_n * h * h)
    gamma = contact[K_DAMPING] / (k_n * h)
    rel = nx * (mx - vsx * h) + ny * (my - vsy * h) + nz * (mz - vsz * h)
    dlam = (-c - alpha_t * lam - gamma * rel) / ((1.0 + gamma) * w_eff + alpha_t)
    if lam + dlam < 0.0:
        dlam = -lam
    lam += dlam
    # generalised impulse (mass x length) on the point, applied to its particles
    jx = dlam * nx
    jy = dlam * ny
    jz = dlam * nz
    # a sphere below the tether pool is a net node or corner mass; the rest is tether
    mu = (contact[K_FRICTION] if persistent and a < contact[K_FIRST_TETHER]
          else contact[K_TETHER_FRICTION])
    if friction and lam > 0.0 and mu > 0.0:
        dx = mx + w_eff * jx - vsx * h
        dy = my + w_eff * jy - vsy * h
        dz = mz + w_eff * jz - vsz * h
        dn = dx * nx + dy * ny + dz * nz
        tx = dx - dn * nx
        ty = dy - dn * ny
        tz = dz - dn * nz
        slip = np.sqrt(tx * tx + ty * ty + tz * tz)
        if slip > 0.0:
            limit = mu * w_eff * lam
            scale = 1.0 if slip <= limit else limit / slip
            jx -= scale * tx / w_eff
            jy -= scale * ty / w_eff
            jz -= scale * tz / w_eff
    fa = ba * wa
    fb = bb * wb
    x[a, 0] += fa * jx
    x[a, 1] += fa * jy
    x[a, 2] += fa * jz
    if bb != 0.0:
        x[b, 0] += fb * jx
        x[b, 1] += fb * jy
        x[b, 2] += fb * jz
    # reaction on the target: minus the impulse given to the point
    inv_h = 1.0 / h
    ix = jx * inv_h
    iy = jy * inv_h
    iz = jz * inv_h
    out[O_IMPULSE + 0] -= ix
    out[O_IMPULSE + 1] -= iy
    out[O_IMPULSE + 2] -= iz
    out[O_ANG_IMPULSE + 0] -= ay * iz - az * iy
    out[O_ANG_IMPULSE + 1] -= az * ix - ax * iz
    out[O_ANG_IMPULSE + 2] -= ax * iy - ay * ix
    return lam


@njit(cache=True)
def _solve_contacts(x, x0, w, radius, shapes, tgt, contact, ct_lam, ct_state, ch_pt, ch_n,
                    span_lam, span_state, cable_radius, out, n_p, h, t_sub, friction):
    """Contacts of every particle (spheres) and every tether section (capsules, tested at the
    deepest of points about contact[K_SPAN_SPACING] apart, the middle on a short one: the
    ends are the particles) with the target.

    Points farther from the centre of mass than the bounding radius plus their radius and
    motion are skipped here, inline (most of them: a call per point costs more than the test).
    """
    ox = tgt[T_POS + 0] + tgt[T_VEL + 0] * t_sub
    oy = tgt[T_POS + 1] + tgt[T_VEL + 1] * t_sub
    oz = tgt[T_POS + 2] + tgt[T_VEL + 2] * t_sub
    bound = contact[K_BOUND]
    for p in range(n_p):
        if w[p] <= 0.0:
            ct_state[p, 6] = 0.0  # a slot reeled onto the drum forgets its contact
            continue
        if ct_lam[p] == 0.0:
            lim = bound + radius[p] + abs(x[p, 0] - x0[p, 0]) + abs(x[p, 1] - x0[p, 1]) \
                + abs(x[p, 2] - x0[p, 2])
            dx = x[p, 0] - ox
            dy = x[p, 1] - oy
            dz = x[p, 2] - oz
            if dx * dx + dy * dy + dz * dz > lim * lim:
                ct_state[p, 6] = 0.0
                ct_state[p, S_DIST] = 1e300
                continue
            if ct_state[p, 6] == 0.0:
                # clear of the surface by more than this substep's travel (which the swept
                # test would sample): no query needed
                lower = _distance_lower_bound(ct_state[p], tgt, dx, dy, dz)
                mx = x[p, 0] - x0[p, 0]
                my = x[p, 1] - x0[p, 1]
                mz = x[p, 2] - x0[p, 2]
                if lower - np.sqrt(mx * mx + my * my + mz * mz) > radius[p] + _BOUND_MARGIN:
                    ct_state[p, S_DIST] = lower
                    continue
        ct_lam[p] = _contact_response(x, x0, w, p, p, 1.0, 0.0, radius[p], shapes, tgt,
                                      contact, ct_lam[p], ct_state[p], out, h, t_sub,
                                      friction, True)
    lim = bound + cable_radius
    spacing = contact[K_SPAN_SPACING]
    for t in range(ch_pt.shape[0]):
        for k in range(ch_n[t] - 1):
            a = ch_pt[t, k]
            b = ch_pt[t, k + 1]
            state = span_state[t, k]
            if span_lam[t, k] == 0.0:
                # the distance to the target changes no faster than the point moves: a point
                # of the span can touch only if an end is within half the span of the surface
                # (ends tested this substep; the anchor, never tested, is far)
                da = ct_state[a, S_DIST] if w[a] > 0.0 else 1e300
                db = ct_state[b, S_DIST] if w[b] > 0.0 else 1e300
                dx = x[b, 0] - x[a, 0]
                dy = x[b, 1] - x[a, 1]
                dz = x[b, 2] - x[a, 2]
                span = np.sqrt(dx * dx + dy * dy + dz * dz)
                reach = 0.5 * span + cable_radius + 1e-3
                if da > reach and db > reach:
                    continue
                # test points about `spacing` apart (one, the middle, on a span of up to 1.5
                # spacings): every point of the span is within half of it of the middle
                n_at = int(span / spacing + 0.5) if spacing > 0.0 else 1
                if n_at < 1:
                    n_at = 1
                half = 0.0 if n_at == 1 else 0.5 * span
                dx = 0.5 * (x[a, 0] + x[b, 0]) - ox
                dy = 0.5 * (x[a, 1] + x[b, 1]) - oy
                dz = 0.5 * (x[a, 2] + x[b, 2]) - oz
                if dx * dx + dy * dy + dz * dz > (lim + half) * (lim + half):
                    continue
                if (_distance_lower_bound(state, tgt, dx, dy, dz) - half
                        > cable_radius + _BOUND_MARGIN):
                    continue
                at = 0.5
                if n_at > 1:
                    # the deepest of the test points takes the contact. The distance changes
                    # no faster than the point moves, so from a point at d the next ones
                    # within d - radius of it cannot touch and are skipped (a long span
                    # between rings mostly lies clear of the target)
                    best = 1e300
                    step = span / n_at
                    q = 0
                    while q < n_at:
                        f = (q + 0.5) / n_at
                        d_q, nx_q, ny_q, nz_q = _target_distance(
                            shapes, tgt, ox, oy, oz,
                            x[a, 0] + f * (x[b, 0] - x[a, 0]),
                            x[a, 1] + f * (x[b, 1] - x[a, 1]),
                            x[a, 2] + f * (x[b, 2] - x[a, 2]))
                        if d_q < best:
                            best = d_q
                            at = f
                        skip = 1
                        if step > 0.0 and d_q - cable_radius > step:
                            skip = int((d_q - cable_radius) / step)
                        q += skip
                state[S_SPAN_AT] = at
            else:
                at = state[S_SPAN_AT]
            span_lam[t, k] = _contact_response(x, x0, w, a, b, 1.0 - at, at, cable_radius,
                                               shapes, tgt, contact, span_lam[t, k], state,
                                               out, h, t_sub, friction, False)


@njit(cache=True)
def _contact_totals(ct_lam, span_lam, ch_n, n_p):
    """Number of active contacts and the sum of their multipliers."""
    n = 0
    total = 0.0
    for p in range(n_p):
        if ct_lam[p] > 0.0:
            n += 1
            total += ct_lam[p]
    for t in range(span_lam.shape[0]):
        for k in range(ch_n[t] - 1):
            if span_lam[t, k] > 0.0:
                n += 1
                total += span_lam[t, k]
    return n, total


@njit(cache=True)
def reel_in_stop(ch_ring, ch_n, sp_rest, anchor_base, winch):
    """The largest winch angle at which every tether whose anchor group holds a ring keeps
    winch[W_RING_STOP] of rest length in that group; inf where none does.

    A ring drawn up to the drum (the net pulled in to the chaser) cannot be wound on: it jams
    at the fairlead and the drum stops. Without the stop the group's rest length went on
    shrinking through zero, and a negative rest pulled with a force the solve turned into
    energy (hundreds of joules in a gain-scheduled capture; docs/model.md: the ring stop).
    """
    stop = np.inf
    radius = winch[W_RADIUS]
    for t in range(ch_n.shape[0]):
        n = ch_n[t]
        if n < 3 or not ch_ring[t, n - 2]:
            continue
        rest = anchor_base[t]
        k = n - 3
        while k >= 0 and ch_ring[t, k + 1]:
            rest += sp_rest[t, k]
            k -= 1
        theta_t = (rest - winch[W_RING_STOP]) / radius
        if theta_t < stop:
            stop = theta_t
    return stop


@njit(cache=True)
def xpbd_step(x, v, w, x0,
              nc_i, nc_j, nc_rest, nc_alpha_t, nc_gamma, nc_denom_inv, nc_lam, nc_tension,
              ch_pt, ch_ring, ch_cool, ch_n, sp_rest, anchor_base, lam_arr, ent_tension,
              anchor_pos, anchor_vel, impulse,
              winch, cable, pool, pool_n, first_tether_particle,
              f_ext, p_radius, shapes, tgt, contact, ct_lam, ct_state, span_lam, span_state,
              ct_out, dt, n_sub, n_iter):
    """Advance the net, tethers and reel coordinate by one step dt in n_sub substeps.

    pool[:pool_n[0]] holds free particle slots (popped from the end); pool_n[1] is one past the
    highest slot ever used, the bound of the particle loops.
    anchor_pos/anchor_vel: winch anchor of each tether at the start of the step (the chaser moves
    kinematically at constant velocity during the step). On return `impulse` holds the impulse
    each tether gave its anchor (to be applied to the chaser), nc_tension / ent_tension the
    step-averaged tension of each net thread / of the group each cable entry belongs to, and
    winch[W_TORQUE_OUT] the step-averaged winch torque. Returns a status code.
    f_ext: constant external force on each particle [N]; p_radius: its contact radius. Target (if shapes has rows): its
    state `tgt` at the start of the step (moving at constant velocity during it, as the
    chaser does); ct_out receives the reaction impulses for it (CONTACT_OUT layout).
    """
    h = dt / n_sub
    inv_h2 = 1.0 / (h * h)
    n_t = ch_pt.shape[0]
    impulse[:, :] = 0.0
    ct_out[:] = 0.0
    has_target = shapes.shape[0] > 0
    cable_radius = cable[C_RADIUS]
    normal_acc = 0.0
    # topology first, so that the tensions reported at the end of the step belong to the
    # chains as they then are
    status = update_topology(x, v, w, ch_pt, ch_ring, ch_cool, ch_n, sp_rest, anchor_base,
                             anchor_vel, impulse, winch, cable, pool, pool_n,
                             first_tether_particle)
    if status != OK:
        return status
    # scratch for the cable solve, sized by the longest chain now (not by the chains'
    # capacity, which is sized for the whole run: zeroing that each step cost more than the
    # net's solve)
    longest = _longest_chain(ch_n)
    u = np.empty((longest, 3))
    work_f = np.empty((12, longest))
    work_i = np.empty((6, longest), dtype=np.int64)
    work_b = np.empty((longest if cable[C_IMPLICIT_TURN] > 0.0 else 1, 26))
    # the groups that were taut at the end of the last (sub)step, as the first guess of the
    # active set (re-activating solve only; the chain's indices are stable from its net end)
    warm = np.zeros((n_t, longest))
    if cable[C_REACTIVATE] > 0.0:
        for t in range(n_t):
            for k in range(ch_n[t]):
                if ent_tension[t, k] > 0.0:
                    warm[t, k] = 1.0
    # high-water mark of particle slots ever used, read after the topology update so that a
    # section paid out into a fresh slot is integrated from this step on
    n_p = pool_n[1]
    nc_tension[:] = 0.0
    ent_tension[:, :] = 0.0
    torque_acc = 0.0
    saturated = 0.0
    stopped = 0.0
    # the topology holds for the whole step, and so does the drum's stop
    theta_stop = reel_in_stop(ch_ring, ch_n, sp_rest, anchor_base, winch)
    mode = int(winch[W_MODE])
    inertia = winch[W_INERTIA]
    radius = winch[W_RADIUS]
    for sub in range(n_sub):
        for t in range(n_t):
            a = ch_pt[t, ch_n[t] - 1]
            for d in range(3):
                x0[a, d] = anchor_pos[t, d] + anchor_vel[t, d] * (sub * h)
                x[a, d] = anchor_pos[t, d] + anchor_vel[t, d] * ((sub + 1) * h)
        # predict particles (no gravity in the thesis' frame; f_ext is for bench tests)
        for p in range(n_p):
            if w[p] > 0.0:
                for d in range(3):
                    x0[p, d] = x[p, d]
                    x[p, d] += h * (v[p, d] + h * w[p] * f_ext[p, d])
        # predict the reel coordinate
        theta0 = winch[W_THETA]
        omega0 = winch[W_OMEGA]
        w_theta = 0.0
        tau_applied = 0.0
        kinematic_omega = 0.0
        is_kinematic = False
        free_drag = 0.0
        if mode == MODE_FREE:
            w_theta = 1.0 / inertia
            # bearing drag, implicit (stable for any value): I (w - w0) / h = -c w before the
            # tension acts
            omega_pred = omega0 / (1.0 + h * winch[W_FREE_DAMPING] / inertia)
            free_drag = inertia * (omega_pred - omega0) / h
            winch[W_THETA] = theta0 + h * omega_pred
        elif mode == MODE_LOCKED:
            is_kinematic = True
            kinematic_omega = 0.0
        else:
            om = winch[W_OMEGA_CMD]
            om_max = winch[W_OMEGA_MAX]
            if om > om_max:
                om = om_max
            elif om < -om_max:
                om = -om_max
            tau_req = inertia * (om - omega0) / h + winch[W_TENSION_TORQUE]
            tau_max = winch[W_TORQUE_MAX]
            if abs(tau_req) <= tau_max:
                is_kinematic = True
                kinematic_omega = om
            else:
                tau_applied = tau_max if tau_req > 0.0 else -tau_max
                w_theta = 1.0 / inertia
                winch[W_THETA] = theta0 + h * (omega0 + h * tau_applied / inertia)
                saturated += 1.0
        if is_kinematic:
            winch[W_THETA] = theta0 + h * kinematic_omega
        at_stop = False
        if winch[W_THETA] > theta_stop and winch[W_THETA] > theta0:
            # against the stop the drum reels in no further (an inelastic stop: the drum's
            # kinetic energy goes into it); tension may still pay out
            winch[W_THETA] = theta_stop if theta_stop > theta0 else theta0
            at_stop = True
            stopped += 1.0
        for t in range(n_t):
            for k in range(ch_n[t]):
                lam_arr[t, k] = 0.0
        nc_lam[:] = 0.0
        if has_target:
            for p in range(n_p):
                ct_lam[p] = 0.0
            for t in range(n_t):
                for k in range(ch_n[t]):
                    span_lam[t, k] = 0.0
        for it in range(n_iter):
            reverse = ((sub + it) % 2) == 1
            _solve_net(x, x0, w, nc_i, nc_j, nc_rest, nc_alpha_t, nc_gamma, nc_denom_inv, nc_lam,
                       reverse)
            _solve_cables(x, x0, w, ch_pt, ch_ring, ch_n, sp_rest, anchor_base, winch, w_theta,
                          cable, lam_arr, warm, work_f, work_i, work_b, u, impulse, h)
            if has_target:
                _solve_contacts(x, x0, w, p_radius, shapes, tgt, contact, ct_lam, ct_state,
                                ch_pt, ch_n, span_lam, span_state, cable_radius, ct_out, n_p,
                                h, (sub + 1) * h, it == n_iter - 1)
        if cable[C_REACTIVATE] > 0.0 and sub < n_sub - 1:
            # the next substep's first guess (the next step's comes from ent_tension)
            for t in range(n_t):
                for k in range(ch_n[t]):
                    warm[t, k] = 1.0 if lam_arr[t, k] < 0.0 else 0.0
        if has_target:
            n_contacts, lam_sum = _contact_totals(ct_lam, span_lam, ch_n, n_p)
            ct_out[O_CONTACTS] = n_contacts
            normal_acc += lam_sum * inv_h2
        # velocities from positions
        inv_h = 1.0 / h
        for p in range(n_p):
            if w[p] > 0.0:
                for d in range(3):
                    v[p, d] = (x[p, d] - x0[p, d]) * inv_h
        winch[W_OMEGA] = (winch[W_THETA] - theta0) * inv_h
        # tension torque at the drum: sum over tethers of the anchor group's tension
        tension_torque = 0.0
        for t in range(n_t):
            n = ch_n[t]
            if n >= 2:
                i0 = n - 2
                while i0 > 0 and ch_ring[t, i0]:
                    i0 -= 1
                tension_torque += -lam_arr[t, i0] * inv_h2 * radius
        winch[W_TENSION_TORQUE] = tension_torque
        if mode == MODE_FREE:
            torque_acc += free_drag     # the bearing's drag (0 for the thesis' free drum)
        elif is_kinematic and at_stop:
            torque_acc += tension_torque  # the motor holds the tension; the stop, the drum
        elif is_kinematic:
            torque_acc += inertia * (winch[W_OMEGA] - omega0) * inv_h + tension_torque
        else:
            torque_acc += tau_applied
        for k in range(nc_lam.shape[0]):
            nc_tension[k] += -nc_lam[k] * inv_h2
        _group_tensions(ch_ring, ch_n, lam_arr, ent_tension, inv_h2)
    inv_sub = 1.0 / n_sub
    for k in range(nc_tension.shape[0]):
        nc_tension[k] *= inv_sub
    for t in range(n_t):
        for k in range(ch_n[t]):
            ent_tension[t, k] *= inv_sub
    winch[W_TORQUE_OUT] = torque_acc * inv_sub
    winch[W_SATURATED] = saturated * inv_sub
    winch[W_STOPPED] = stopped * inv_sub
    ct_out[O_NORMAL_FORCE] = normal_acc * inv_sub
    return status


@njit(cache=True)
def _longest_chain(ch_n):
    """Entries in the longest tether chain (at least 2): the size of per-chain scratch."""
    longest = 2
    for t in range(ch_n.shape[0]):
        if ch_n[t] > longest:
            longest = ch_n[t]
    return longest


@njit(cache=True)
def peak_tension(ent_tension, ch_n):
    """Largest step-averaged group tension over every tether's spans [N] (the substep rule's
    input: a numpy reduction over the chains' capacity would cost more)."""
    peak = 0.0
    for t in range(ch_n.shape[0]):
        for k in range(ch_n[t] - 1):
            if ent_tension[t, k] > peak:
                peak = ent_tension[t, k]
    return peak


@njit(cache=True)
def _span_length(x, p, q):
    # products, not ** 2: compiled, numba squares by multiplying, while numpy's scalar ** 2
    # calls pow(), which can round the last bit differently; the uncompiled reference run
    # must give the same bits (test_kernels_reference)
    dx = x[q, 0] - x[p, 0]
    dy = x[q, 1] - x[p, 1]
    dz = x[q, 2] - x[p, 2]
    return np.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, inline="always")
def _take_slot(pool, pool_n, n, cap):
    """A free particle slot for a new entry of a chain of n entries, or minus the status code
    (pool empty, chain full). Slots hold tether particles only, never index 0."""
    if pool_n[0] == 0:
        return -ERR_POOL_EMPTY
    if n + 1 > cap:
        return -ERR_CHAIN_FULL
    pool_n[0] -= 1
    r = pool[pool_n[0]]
    if r + 1 > pool_n[1]:
        pool_n[1] = r + 1
    return r


@njit(cache=True)
def _split_long_spans(x, v, w, ch_pt, ch_ring, ch_cool, ch_n, sp_rest, a_vel, impulse, cable,
                      pool, pool_n, t):
    """Split every span of tether t but the anchor span whose rest exceeds C_SPLIT sections
    (one split per span per step: a long span halves each step)."""
    section = cable[C_SECTION]
    m_sec = cable[C_MASS]
    limit = cable[C_SPLIT] * section
    if limit <= 0.0:
        return OK
    cap = ch_pt.shape[1]
    n = ch_n[t]
    k = 0
    while k < n - 2:  # the anchor span (n - 2) is cut at the drum
        if sp_rest[t, k] <= limit:
            k += 1
            continue
        r = _take_slot(pool, pool_n, n, cap)
        if r < 0:
            return -r
        p = ch_pt[t, k]
        q = ch_pt[t, k + 1]
        for d in range(3):
            x[r, d] = 0.5 * (x[p, d] + x[q, d])
            v[r, d] = a_vel[t, d]
            impulse[t, d] -= m_sec * v[r, d]
        w[r] = 1.0 / m_sec
        # entries k+1.. and spans k+1.. move up by one
        for e in range(n, k + 1, -1):
            ch_pt[t, e] = ch_pt[t, e - 1]
            ch_ring[t, e] = ch_ring[t, e - 1]
            ch_cool[t, e] = ch_cool[t, e - 1]
        for e in range(n - 1, k + 1, -1):
            sp_rest[t, e] = sp_rest[t, e - 1]
        ch_pt[t, k + 1] = r
        ch_ring[t, k + 1] = False
        ch_cool[t, k + 1] = 0
        half = 0.5 * sp_rest[t, k]
        sp_rest[t, k] = half
        sp_rest[t, k + 1] = half
        n += 1
        ch_n[t] = n
        k += 2
    return OK


@njit(cache=True)
def update_topology(x, v, w, ch_pt, ch_ring, ch_cool, ch_n, sp_rest, anchor_base,
                    a_vel, impulse, winch, cable, pool, pool_n, first_tether_particle):
    """Move tether material through rings and on/off the drum.

    1. Within each group, share the rest length out in proportion to the span lengths (equal
       strain: the frictionless rings carry equal tension on both sides).
    2. A tether particle that has reached a ring passes through it: it is put at the ring and
       the entries swap, with rest lengths moved so that no group changes length or rest
       (material is conserved exactly, and no constraint is violated by the swap). A cooldown
       flag stops it passing back until it has moved away.
    3. At the winch: a particle reeled onto the drum is removed, its momentum going to the
       chaser; while spooling out, a new particle is paid out moving with the anchor plus
       (cable[C_PAYOUT_ALONG] = 1) the tether's speed along its direction, its momentum taken
       from the chaser.
    """
    theta = winch[W_THETA]
    radius = winch[W_RADIUS]
    section = cable[C_SECTION]
    m_sec = cable[C_MASS]
    n_t = ch_pt.shape[0]
    cap = ch_pt.shape[1]
    lengths = np.empty(_longest_chain(ch_n))
    for t in range(n_t):
        n = ch_n[t]
        if n < 2:
            continue
        # 1. proportional share of rest length within groups that contain rings
        i0 = 0
        while i0 < n - 1:
            i1 = i0 + 1
            while i1 < n - 1 and ch_ring[t, i1]:
                i1 += 1
            if i1 - i0 > 1:
                has_anchor = i1 == n - 1
                s_rest = 0.0
                total = 0.0
                for k in range(i0, i1):
                    if has_anchor and k == i1 - 1:
                        s_rest += anchor_base[t] - radius * theta
                    else:
                        s_rest += sp_rest[t, k]
                    lengths[k] = _span_length(x, ch_pt[t, k], ch_pt[t, k + 1])
                    total += lengths[k]
                if total > 1e-12:
                    for k in range(i0, i1):
                        share = s_rest * lengths[k] / total
                        if has_anchor and k == i1 - 1:
                            anchor_base[t] = share + radius * theta
                        else:
                            sp_rest[t, k] = share
            i0 = i1
        # 2. particles passing through rings
        swap_eps = cable[C_SWAP] * section
        for k in range(n):
            if ch_cool[t, k] != 0:
                far = True
                if k > 0 and ch_ring[t, k - 1] and sp_rest[t, k - 1] < 2.0 * swap_eps:
                    far = False
                if k < n - 2 and ch_ring[t, k + 1] and sp_rest[t, k] < 2.0 * swap_eps:
                    far = False
                if far:
                    ch_cool[t, k] = 0
        k = 0
        while k < n - 2:  # the last span is the anchor span: no rings beyond it
            a = ch_pt[t, k]
            b = ch_pt[t, k + 1]
            a_free = a >= first_tether_particle
            b_free = b >= first_tether_particle
            swapped = False
            if sp_rest[t, k] < swap_eps:
                if ch_ring[t, k] and b_free and not ch_ring[t, k + 1] and ch_cool[t, k + 1] == 0:
                    swapped = True
                elif ch_ring[t, k + 1] and a_free and not ch_ring[t, k] and ch_cool[t, k] == 0:
                    swapped = True
            if swapped:
                # The particle sits within swap_eps of the ring: put it exactly at the ring and
                # give the tiny span's rest length to the span on its far side, so no group's
                # length or rest changes (a fold of 2 d would kick the tether at 2 d / h).
                tiny = sp_rest[t, k]
                if a_free:  # (p, R) -> (R, p)
                    p_idx = a
                    r_idx = b
                    sp_rest[t, k - 1] += tiny
                else:       # (R, p) -> (p, R)
                    p_idx = b
                    r_idx = a
                    if k + 1 == n - 2:
                        anchor_base[t] += tiny
                    else:
                        sp_rest[t, k + 1] += tiny
                sp_rest[t, k] = 0.0
                # the ring turns the passing material: its speed along the tether carries on
                # along the far side; the ring node takes the reaction (momentum conserved)
                if a_free:
                    q_in = ch_pt[t, k - 1]
                    q_out = ch_pt[t, k + 2]
                else:
                    q_in = ch_pt[t, k + 2]
                    q_out = ch_pt[t, k - 1]
                in_x = x[r_idx, 0] - x[q_in, 0]
                in_y = x[r_idx, 1] - x[q_in, 1]
                in_z = x[r_idx, 2] - x[q_in, 2]
                out_x = x[q_out, 0] - x[r_idx, 0]
                out_y = x[q_out, 1] - x[r_idx, 1]
                out_z = x[q_out, 2] - x[r_idx, 2]
                n_in = np.sqrt(in_x * in_x + in_y * in_y + in_z * in_z)
                n_out = np.sqrt(out_x * out_x + out_y * out_y + out_z * out_z)
                if n_in > 1e-12 and n_out > 1e-12:
                    speed = ((v[p_idx, 0] - v[r_idx, 0]) * in_x + (v[p_idx, 1] - v[r_idx, 1]) * in_y
                             + (v[p_idx, 2] - v[r_idx, 2]) * in_z) / n_in
                    m_p = 1.0 / w[p_idx]
                    new_v0 = v[r_idx, 0] + speed * out_x / n_out
                    new_v1 = v[r_idx, 1] + speed * out_y / n_out
                    new_v2 = v[r_idx, 2] + speed * out_z / n_out
                    dp0 = m_p * (new_v0 - v[p_idx, 0])
                    dp1 = m_p * (new_v1 - v[p_idx, 1])
                    dp2 = m_p * (new_v2 - v[p_idx, 2])
                    v[p_idx, 0] = new_v0
                    v[p_idx, 1] = new_v1
                    v[p_idx, 2] = new_v2
                    v[r_idx, 0] -= dp0 * w[r_idx]
                    v[r_idx, 1] -= dp1 * w[r_idx]
                    v[r_idx, 2] -= dp2 * w[r_idx]
                for d in range(3):
                    x[p_idx, d] = x[r_idx, d]
                ch_pt[t, k] = b
                ch_pt[t, k + 1] = a
                ring_k = ch_ring[t, k]
                ch_ring[t, k] = ch_ring[t, k + 1]
                ch_ring[t, k + 1] = ring_k
                ch_cool[t, k] = 0
                ch_cool[t, k + 1] = 0
                if a_free:
                    ch_cool[t, k + 1] = 1
                else:
                    ch_cool[t, k] = 1
                k += 2
            else:
                k += 1
        # 2b. a span that holds more material than C_SPLIT sections is split at its middle
        # by a new particle, so the tether keeps about one particle per section: its mass,
        # and the joints that let it wrap. Such a span is made when the drum pays out while
        # a ring sits at it (the anchor span then stays short, and the material goes
        # through the ring without a section being cut: up to 8.7 m in the coarse capture
        # free flight). The particle starts at the chaser's velocity with its momentum
        # taken from the chaser, as a paid-out section does (it adds no energy).
        status = _split_long_spans(x, v, w, ch_pt, ch_ring, ch_cool, ch_n, sp_rest, a_vel,
                                   impulse, cable, pool, pool_n, t)
        if status != OK:
            return status
        # 3. winch end
        n = ch_n[t]
        anchor = ch_pt[t, n - 1]
        s_anchor = anchor_base[t] - radius * theta
        q = ch_pt[t, n - 2]
        if s_anchor < cable[C_REMOVE] * section and q >= first_tether_particle and n >= 3:
            for d in range(3):
                impulse[t, d] += m_sec * v[q, d]
                v[q, d] = 0.0
            w[q] = 0.0
            pool[pool_n[0]] = q
            pool_n[0] += 1
            anchor_base[t] += sp_rest[t, n - 3]
            ch_pt[t, n - 2] = anchor
            ch_ring[t, n - 2] = False
            ch_cool[t, n - 2] = 0
            ch_n[t] = n - 1
        elif s_anchor > cable[C_INSERT] * section:
            r = _take_slot(pool, pool_n, n, cap)
            if r < 0:
                return -r
            frac = (s_anchor - section) / s_anchor
            # the drum pays material out along the tether at the spooling speed: the new
            # section moves with the anchor plus the tether's speed along its own direction
            # (or, C_PAYOUT_ALONG = 0, with the anchor alone)
            ux = x[q, 0] - x[anchor, 0]
            uy = x[q, 1] - x[anchor, 1]
            uz = x[q, 2] - x[anchor, 2]
            nu = np.sqrt(ux * ux + uy * uy + uz * uz)
            along = 0.0
            if nu > 1e-12:
                ux /= nu
                uy /= nu
                uz /= nu
                along = ((v[q, 0] - a_vel[t, 0]) * ux + (v[q, 1] - a_vel[t, 1]) * uy
                         + (v[q, 2] - a_vel[t, 2]) * uz)
            if along < 0.0:
                along = 0.0
            along *= cable[C_PAYOUT_ALONG]
            unit = (ux, uy, uz)
            for d in range(3):
                x[r, d] = x[anchor, d] + (x[q, d] - x[anchor, d]) * frac
                v[r, d] = a_vel[t, d] + along * unit[d]
                impulse[t, d] -= m_sec * v[r, d]
            w[r] = 1.0 / m_sec
            ch_pt[t, n - 1] = r
            ch_ring[t, n - 1] = False
            ch_cool[t, n - 1] = 0
            ch_pt[t, n] = anchor
            ch_ring[t, n] = False
            ch_cool[t, n] = 0
            sp_rest[t, n - 2] = section
            anchor_base[t] -= section
            ch_n[t] = n + 1
    return OK


@njit(cache=True)
def explicit_spring_step(x, v, inv_m, nc_i, nc_j, nc_rest, nc_k, nc_c, force, dt, n_steps):
    """Reference: symplectic Euler with tension-only spring-dampers (Eq. 2.1), n_steps of dt."""
    m = nc_i.shape[0]
    n_p = x.shape[0]
    for _ in range(n_steps):
        force[:, :] = 0.0
        for k in range(m):
            i = nc_i[k]
            j = nc_j[k]
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            dz = x[j, 2] - x[i, 2]
            length = np.sqrt(dx * dx + dy * dy + dz * dz)
            if length <= nc_rest[k] or length < 1e-12:
                continue
            nx = dx / length
            ny = dy / length
            nz = dz / length
            rate = (nx * (v[j, 0] - v[i, 0]) + ny * (v[j, 1] - v[i, 1])
                    + nz * (v[j, 2] - v[i, 2]))
            f = nc_k[k] * (length - nc_rest[k]) + nc_c[k] * rate
            if f < 0.0:
                f = 0.0
            force[i, 0] += f * nx
            force[i, 1] += f * ny
            force[i, 2] += f * nz
            force[j, 0] -= f * nx
            force[j, 1] -= f * ny
            force[j, 2] -= f * nz
        for p in range(n_p):
            for d in range(3):
                v[p, d] += dt * force[p, d] * inv_m[p]
                x[p, d] += dt * v[p, d]


@njit(cache=True)
def enclosure_hits(positions, triangles, centre, dirs, hit):
    """Number of the rays `dirs` from `centre` that meet a triangle of the net, and in `hit`
    (one flag a ray) which: the compiled twin of `capture_criteria.enclosure_rays` (numpy,
    all rays against all triangles, about 25 ms a call on the 23 x 23 net), with the same
    arithmetic, each ray stopping at its first hit (about 2.7 ms)."""
    n_tri = triangles.shape[0]
    p0 = np.empty((n_tri, 3))
    e1 = np.empty((n_tri, 3))
    e2 = np.empty((n_tri, 3))
    q = np.empty((n_tri, 3))
    for t in range(n_tri):
        a = triangles[t, 0]
        b = triangles[t, 1]
        c = triangles[t, 2]
        for k in range(3):
            p0[t, k] = positions[a, k] - centre[k]
            e1[t, k] = positions[b, k] - positions[a, k]
            e2[t, k] = positions[c, k] - positions[a, k]
        # tvec = -p0 (the ray's origin minus vertex 0); q = tvec x e1
        tx = -p0[t, 0]
        ty = -p0[t, 1]
        tz = -p0[t, 2]
        q[t, 0] = ty * e1[t, 2] - tz * e1[t, 1]
        q[t, 1] = tz * e1[t, 0] - tx * e1[t, 2]
        q[t, 2] = tx * e1[t, 1] - ty * e1[t, 0]
    hits = 0
    for r in range(dirs.shape[0]):
        hit[r] = False
        dx = dirs[r, 0]
        dy = dirs[r, 1]
        dz = dirs[r, 2]
        for t in range(n_tri):
            px = dy * e2[t, 2] - dz * e2[t, 1]
            py = dz * e2[t, 0] - dx * e2[t, 2]
            pz = dx * e2[t, 1] - dy * e2[t, 0]
            det = px * e1[t, 0] + py * e1[t, 1] + pz * e1[t, 2]
            if not abs(det) > 1e-12:
                continue
            inv = 1.0 / det
            u = (px * -p0[t, 0] + py * -p0[t, 1] + pz * -p0[t, 2]) * inv
            if not u >= 0.0:
                continue
            v = (dx * q[t, 0] + dy * q[t, 1] + dz * q[t, 2]) * inv
            if not (v >= 0.0 and u + v <= 1.0):
                continue
            dist = (q[t, 0] * e2[t, 0] + q[t, 1] * e2[t, 1] + q[t, 2] * e2[t, 2]) * inv
            if dist > 0.0:
                hits += 1
                hit[r] = True
                break
    return hits
