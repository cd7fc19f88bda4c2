"""Numba kernels of the built-in DEM engine (plain arrays in, plain arrays out).

Conventions
-----------
* Cubic periodic box of edge ``L``; flow along x, gradient along z, Lees-Edwards (LE) boundaries
  in z: the image of a particle at ``z + L`` sits at ``x + offset`` and moves with
  ``v_x + gdot L``; ``offset = gdot L t (mod L)``.
* Velocities are *peculiar*: ``c = v - gdot (z - L/2) e_x``.  Newton's law in the lab frame then
  reads ``dx/dt = c + gdot (z - L/2) e_x``, ``dc/dt = F/m - gdot c_z e_x`` exactly, and a particle
  crossing a z boundary keeps its peculiar velocity.  The relative velocity of a pair is
  ``c_i - c_j + gdot dz e_x`` with ``dz`` the minimum-image separation, which contains the LE
  velocity jump for pairs straddling the boundary.
* Pairs live in two half Verlet lists (CSR, ``i < j``) of all pairs within
  ``r_list = r_cut + skin``, built together from a cell list in O(N): the *near* list
  (``nl_start``, ``nl_j``, with the tangential spring ``hist`` of each pair) of the pairs
  closer than ``r_near = d + skin`` at the build, and the *far* list (``fl_start``, ``fl_j``,
  no history) of the others, which cannot touch before the next build (see
  :func:`build_neighbor_list`) and feel only the vdW force Eq. (3).  Without vdW
  ``r_list = r_near`` and the far list is empty.  The contact history is carried over to the
  new near list at every rebuild, so it survives boundary crossings and re-wraps of the LE
  shift.
* Contact law Eqs. (1)-(2) (LAMMPS gran/hooke/history and gran/hertz/history): normal
  ``f(delta d/4) [k_n delta - gamma_n m_eff v_n]``, tangential ``-f k_t u_t`` (gamma_t = 0),
  ``|F_t| <= mu |F_n|`` with F_n the contact force of Eq. (1); u_t is projected onto the
  tangent plane every step.  Cohesion: vdW Eq. (3), saturated below s_min and cut at s_max, or
  Rognon Eq. (4) in contact.
* Memory safety: the kernels are compiled without bounds checking, so every kernel that
  indexes with a stored or computed index checks its inputs first (array lengths, the CSR row
  starts, the positions a cell index is computed from) and raises ``ValueError`` or returns a
  status instead of writing out of bounds; a kernel never writes beyond an array's capacity
  (a full pair list reports the capacity it needs, no pair is dropped).
* Compiled with ``cache=True``, ``error_model="numpy"`` (no zero-division checks) and
  ``fastmath={"contract"}`` (fused multiply-add only: no reassociation, IEEE NaN/inf kept), so
  runs are bit-reproducible on one machine.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .layout import (
    ACC_CONTACT,
    ACC_COUNT,
    ACC_KINETIC,
    BAD_POSITION,
    COH_ROGNON,
    COH_VDW,
    N_ACC,
    N_SF,
    NEED_CAPACITY,
    N_PRM,
    NEED_FAR_CAPACITY,
    OK,
    OVERLAP_BLOWUP,
    P_COH,
    P_DIAM,
    P_DRAG,
    P_GN,
    P_HAM,
    P_HERTZ,
    P_INERTIA,
    P_KN,
    P_KT,
    P_MASS,
    P_MEFF,
    P_MU,
    P_NA,
    P_SMAX,
    P_SMIN,
    SF_LAST_BUILD,
    SF_MAX_DISP,
    SF_OFFSET,
    SF_STEP,
    SF_TIME,
    SF_VMAX,
    VELOCITY_BLOWUP,
)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def min_image(dx, dy, dz, L, offset):
    """Minimum-image separation in the LE box (dz first, then the shifted dx, then dy)."""
    half = 0.5 * L
    if dz > half:
        dz -= L
        dx -= offset
    elif dz < -half:
        dz += L
        dx += offset
    # |dx| < 2 L and |dy| < L for wrapped positions: conditional shifts, no division
    while dx > half:
        dx -= L
    while dx < -half:
        dx += L
    if dy > half:
        dy -= L
    elif dy < -half:
        dy += L
    return dx, dy, dz


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def vdw_force(s, ham, diam, s_min, s_max):
    """Magnitude (negative = attractive) of the vdW force Eq. (3) at gap ``s``.

    Saturated at ``s_min`` for ``s < s_min`` (overlap included), zero for ``s >= s_max``.
    """
    if s >= s_max:
        return 0.0
    if s < s_min:
        s = s_min
    d = diam
    d6 = d * d * d * d * d * d
    a = s + 2.0 * d
    b = s + d
    return -ham * d6 / (6.0 * s * s * a * a * b * b * b)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def wrap_positions(pos, L, offset):
    """Bring all particles into [0, L)^3, applying the LE x shift on z crossings."""
    n = pos.shape[0]
    for i in range(n):
        z = pos[i, 2]
        x = pos[i, 0]
        if z >= L or z < 0.0:
            k = math.floor(z / L)
            z -= k * L
            x -= k * offset
            if z >= L:
                z -= L
                x -= offset
        x -= L * math.floor(x / L)
        if x >= L:
            x -= L
        y = pos[i, 1]
        y -= L * math.floor(y / L)
        if y >= L:
            y -= L
        pos[i, 0] = x
        pos[i, 1] = y
        pos[i, 2] = z


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _check_csr(start, n, cap):
    """Raise ``ValueError`` unless ``start`` is a valid CSR row-start array of ``n`` rows into
    arrays of length ``cap`` (``start[0] = 0``, non-decreasing, ``start[n] <= cap``): every
    ``k`` in ``range(start[i], start[i + 1])`` is then a valid index."""
    if start.shape[0] < n + 1:
        raise ValueError("pair list: the row-start array must have N + 1 entries")
    if start[0] != 0:
        raise ValueError("pair list: row starts must begin at 0")
    for i in range(n):
        if start[i + 1] < start[i]:
            raise ValueError("pair list: row starts must be non-decreasing")
    if start[n] > cap:
        raise ValueError("pair list: row starts point beyond the pair arrays (capacity)")


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _wrap_cell(c, ncell):
    """``c % ncell`` for a cell index at most a few periods out of range (no integer
    division: the cell loop of the list build calls this for every cell it visits)."""
    while c < 0:
        c += ncell
    while c >= ncell:
        c -= ncell
    return c


def near_range(diam: float, skin: float, r_list: float) -> float:
    """Range ``r_near = min(d + skin, r_list)`` of the near pair list: a pair farther apart
    than this at a list build cannot touch before the next build (:func:`build_neighbor_list`)."""
    return min(diam + skin, r_list)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def build_neighbor_list(
    pos, L, offset, r_list, r_near, ncell, head, nxt, stamp,
    old_start, old_j, old_hist, new_start, new_j, new_hist, new_fstart, new_fj,
):
    """Half Verlet lists of the pairs within ``r_list`` from a cell list, O(N): the pairs
    closer than ``r_near`` into the near list (``new_start``, ``new_j``, ``new_hist``), the
    others into the far list (``new_fstart``, ``new_fj``, no history), in one pass.

    Why a far pair needs no contact path (``r_near = d + skin``, :func:`near_range`):
    :func:`run_steps` rebuilds the lists before any step after which
    ``2 D + |gdot| r_list t_since`` could exceed ``skin`` (``D`` = the largest non-affine
    displacement since the build, ``t_since`` = time since the build).  Between builds the
    separation of a pair is ``r(t) = A r_0 + e`` with ``A`` the affine shear of strain
    ``g = |gdot| t_since`` (smallest singular value ``sqrt(1 + g^2/4) - g/2 >= 1 - g/2``) and
    ``|e| <= 2 D (1 + g)`` (the non-affine displacements and the shear of their z part), so for
    ``|r_0| >= d + skin``: ``|r(t)| - d >= skin - g (d + skin) / 2 - 2 D (1 + g)
    >= (skin - 2 D - g r_list) + g (r_list - (d + skin) / 2 - 2 D) > 0`` whenever the
    criterion holds and ``gdot != 0`` (``r_list >= d + skin`` and ``2 D <= skin < d``), and
    ``>= 0`` at ``gdot = 0``: a far pair cannot reach contact (``r < d``) before the next
    build.  This is the same margin with which, without vdW (``r_list = d + skin``), a pair
    outside the list cannot touch.  Its spring is then zero (no history is stored for it), and
    a pair that was far at the previous build carries no history into the new near list.

    History of near pairs already in the old near list is copied over.  Returns
    ``(m, mf)``, the numbers of near and far pairs; if one exceeds the capacity of its arrays
    (``new_j``/``new_hist``, ``new_fj``) nothing beyond capacity is written and the caller must
    enlarge the arrays and build again.  Returns ``(-1 - i, 0)`` (nothing built) if particle
    ``i`` has a position that is not finite or lies outside ``[0, L]^3``: a cell index
    computed from it would point outside the cell arrays.  Raises ``ValueError`` if the arrays
    do not have the lengths the lists need or ``r_near`` is not in ``(0, r_list]``.
    """
    n = pos.shape[0]
    if ncell < 1 or not (L > 0.0) or not (r_list > 0.0):
        raise ValueError("build_neighbor_list: need ncell >= 1, L > 0 and r_list > 0")
    if not (r_near > 0.0 and r_near <= r_list):
        raise ValueError("build_neighbor_list: need 0 < r_near <= r_list")
    nc3 = ncell * ncell * ncell
    if head.shape[0] < nc3 or stamp.shape[0] < nc3 or nxt.shape[0] < n:
        raise ValueError("build_neighbor_list: cell arrays shorter than ncell**3 (head, stamp) or N (nxt)")
    if new_start.shape[0] < n + 1 or new_fstart.shape[0] < n + 1:
        raise ValueError("build_neighbor_list: new row-start arrays shorter than N + 1")
    if new_hist.shape[0] > 0 and new_hist.shape[1] < 3:
        raise ValueError("build_neighbor_list: new_hist needs 3 columns")
    _check_csr(old_start, n, min(old_j.shape[0], old_hist.shape[0]))
    cs = L / ncell
    for i in range(n):
        # positions must be finite and in the box (NaN fails every comparison)
        if not (pos[i, 0] >= 0.0 and pos[i, 0] <= L and pos[i, 1] >= 0.0 and pos[i, 1] <= L
                and pos[i, 2] >= 0.0 and pos[i, 2] <= L):
            return -1 - i, 0
    for c in range(nc3):
        head[c] = -1
        stamp[c] = -1
    for i in range(n):
        cx = int(pos[i, 0] / cs)
        cy = int(pos[i, 1] / cs)
        cz = int(pos[i, 2] / cs)
        if cx >= ncell:
            cx = ncell - 1
        if cy >= ncell:
            cy = ncell - 1
        if cz >= ncell:
            cz = ncell - 1
        c = (cz * ncell + cy) * ncell + cx
        nxt[i] = head[c]
        head[c] = i
    rl2 = r_list * r_list
    rn2 = r_near * r_near
    cap = min(new_j.shape[0], new_hist.shape[0])
    capf = new_fj.shape[0]
    # squared distance of each near pair, the key of the row sort below (computed once)
    key = np.empty(cap)
    m = 0
    mf = 0
    for i in range(n):
        new_start[i] = m
        new_fstart[i] = mf
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        zlo = int(math.floor((zi - r_list) / cs))
        zhi = int(math.floor((zi + r_list) / cs))
        ylo = int(math.floor((yi - r_list) / cs))
        yhi = int(math.floor((yi + r_list) / cs))
        os_start = old_start[i]
        os_end = old_start[i + 1]
        for czr in range(zlo, zhi + 1):
            sh = 0.0
            if czr < 0:
                sh = offset
            elif czr >= ncell:
                sh = -offset
            cz = _wrap_cell(czr, ncell)
            xlo = int(math.floor((xi + sh - r_list) / cs))
            xhi = int(math.floor((xi + sh + r_list) / cs))
            for cyr in range(ylo, yhi + 1):
                cy = _wrap_cell(cyr, ncell)
                for cxr in range(xlo, xhi + 1):
                    cx = _wrap_cell(cxr, ncell)
                    c = (cz * ncell + cy) * ncell + cx
                    if stamp[c] == i:
                        continue
                    stamp[c] = i
                    j = head[c]
                    # a cell's chain lists its particles in decreasing index order, so the
                    # partners j > i come first and the walk stops at the first j <= i
                    while j > i:
                        dx, dy, dz = min_image(
                            xi - pos[j, 0], yi - pos[j, 1], zi - pos[j, 2], L, offset
                        )
                        r2 = dx * dx + dy * dy + dz * dz
                        if r2 < rn2:
                            if m < cap:
                                new_j[m] = j
                                key[m] = r2
                                h0 = 0.0
                                h1 = 0.0
                                h2 = 0.0
                                for k in range(os_start, os_end):
                                    if old_j[k] == j:
                                        h0 = old_hist[k, 0]
                                        h1 = old_hist[k, 1]
                                        h2 = old_hist[k, 2]
                                        break
                                new_hist[m, 0] = h0
                                new_hist[m, 1] = h1
                                new_hist[m, 2] = h2
                            m += 1
                        elif r2 < rl2:
                            if mf < capf:
                                new_fj[mf] = j
                            mf += 1
                        j = nxt[j]
        # order the near row by distance: touching pairs first, so that the contact branch of
        # a pair-by-pair loop is taken in runs (fewer mispredictions)
        if m <= cap:
            r0 = new_start[i]
            for a in range(r0 + 1, m):
                ja = new_j[a]
                ha0 = new_hist[a, 0]
                ha1 = new_hist[a, 1]
                ha2 = new_hist[a, 2]
                ka = key[a]
                b = a - 1
                while b >= r0:
                    if key[b] <= ka:
                        break
                    new_j[b + 1] = new_j[b]
                    key[b + 1] = key[b]
                    new_hist[b + 1, 0] = new_hist[b, 0]
                    new_hist[b + 1, 1] = new_hist[b, 1]
                    new_hist[b + 1, 2] = new_hist[b, 2]
                    b -= 1
                new_j[b + 1] = ja
                key[b + 1] = ka
                new_hist[b + 1, 0] = ha0
                new_hist[b + 1, 1] = ha1
                new_hist[b + 1, 2] = ha2
    new_start[n] = m
    new_fstart[n] = mf
    return m, mf


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _check_pair_arrays(pos, vel, omega, nl_start, nl_j, hist, fl_start, fl_j, prm, force,
                       torque, acc):
    """Raise ``ValueError`` unless the arrays the force loop indexes have consistent
    lengths: per-particle arrays of N rows and 3 columns, a valid CSR near list into ``nl_j``
    and ``hist``, a valid CSR far list into ``fl_j``, a full parameter vector and a stress
    accumulator of :data:`N_ACC` entries.  (Partner indices ``nl_j``, ``fl_j`` come from
    :func:`build_neighbor_list` or a validated checkpoint.)"""
    n = pos.shape[0]
    if pos.shape[1] < 3 or hist.shape[1] < 3:
        raise ValueError("positions and history need 3 columns")
    if (vel.shape[0] != n or omega.shape[0] != n or force.shape[0] != n or torque.shape[0] != n
            or vel.shape[1] < 3 or omega.shape[1] < 3 or force.shape[1] < 3 or torque.shape[1] < 3):
        raise ValueError("vel, omega, force and torque must have shape (N, 3) like pos")
    if prm.shape[0] < N_PRM:
        raise ValueError("parameter vector shorter than N_PRM (use make_params)")
    if acc.shape[0] < N_ACC:
        raise ValueError("stress accumulator shorter than N_ACC = 19")
    _check_csr(nl_start, n, min(nl_j.shape[0], hist.shape[0]))
    _check_csr(fl_start, n, fl_j.shape[0])


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def compute_forces(
    pos, vel, omega, nl_start, nl_j, hist, fl_start, fl_j, L, offset, gdot, prm, dt,
    update_hist, force, torque, acc, do_acc,
):
    """Pair forces and torques, Eqs. (1)-(4), over the near list (``nl_start``, ``nl_j``,
    springs ``hist``) and the far list (``fl_start``, ``fl_j``: vdW only); returns the largest
    overlap delta.

    ``update_hist``: advance the tangential springs by ``v_t dt`` (a time step) or only read
    them (a measurement).  ``do_acc``: add the contact virial ``sum r_ij F_ij`` to the
    ``ACC_CONTACT`` block of ``acc``.
    ``force`` and ``torque`` are overwritten.  Raises ``ValueError`` if the arrays are
    inconsistent (see :func:`_check_pair_arrays`).
    """
    _check_pair_arrays(pos, vel, omega, nl_start, nl_j, hist, fl_start, fl_j, prm, force,
                       torque, acc)
    for i in range(pos.shape[0]):
        force[i, 0] = 0.0
        force[i, 1] = 0.0
        force[i, 2] = 0.0
        torque[i, 0] = 0.0
        torque[i, 1] = 0.0
        torque[i, 2] = 0.0
    fb, ib = pair_scratch()
    pi = np.empty(nl_start[pos.shape[0]], np.int64)
    pair_rows(nl_start, pos.shape[0], pi)
    fpi = np.empty(fl_start[pos.shape[0]], np.int64)
    pair_rows(fl_start, pos.shape[0], fpi)
    return _pair_forces(pos, vel, omega, nl_start, nl_j, hist, fl_start, fl_j, L, offset, gdot,
                        prm, dt, update_hist, force, torque, acc, do_acc, fb, ib, pi, fpi)


# ---------------------------------------------------------------------------- pair forces
# The pair loop works in stages so that the arithmetic of the contact law and of the vdW
# force runs on SIMD registers.  The list is taken in chunks of BLOCK pairs (in list order,
# one flat loop over the pairs with the row of each pair from ``pair_rows``: no inner loop
# whose exit mispredicts at every row); a branch-free scan of a chunk computes the minimum
# image and r^2 and compacts the touching pairs into a contact block and the other pairs
# inside the vdW range into a vdW block (every pair is written to the next free slot, the
# slot count advances only for the pairs that belong there); the contact block's velocities,
# spins and springs are gathered; each block is evaluated by a loop without gathers or
# scatters, which LLVM vectorises (the fields of a block lie at compile-time constant
# distances in one scratch array, so no run-time alias checks are needed); the forces,
# torques, springs and virial are then scattered back.  On the reference scene the force
# loop is 1.3-1.4x faster than one scalar loop doing all of this pair by pair
# (docs/validation/dem.md, Speed).

#: pairs per block of the gather-compute-scatter pair loop (fits the L1 cache)
BLOCK = 128
# fields of the contact block, each BLOCK entries long, in the float scratch array
C_DX = 0
C_DY = 1
C_DZ = 2
C_R2 = 3
C_VX = 4   # relative velocity c_i - c_j + gdot dz e_x
C_VY = 5
C_VZ = 6
C_WX = 7   # omega_i + omega_j
C_WY = 8
C_WZ = 9
C_HX = 10  # tangential spring (in: stored, out: advanced, projected, Coulomb-limited)
C_HY = 11
C_HZ = 12
C_FX = 13  # force on i
C_FY = 14
C_FZ = 15
C_TX = 16  # torque on i (the same on j)
C_TY = 17
C_TZ = 18
N_CF = 19
# fields of the vdW block (pairs inside r_c that do not touch), after the contact block
V_OFF = N_CF * BLOCK
V_DX = 0
V_DY = 1
V_DZ = 2
V_R2 = 3
V_FX = 4
V_FY = 5
V_FZ = 6
N_VF = 7
#: length of the float scratch array of :func:`_pair_forces`
N_SCRATCH_F = (N_CF + N_VF) * BLOCK
#: length of the integer scratch array: list slot k, i and j of the touching pairs, i and j
#: of the vdW pairs
N_SCRATCH_I = 5 * BLOCK


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def pair_scratch():
    """Scratch arrays (float, int) of the blocked pair loop :func:`_pair_forces`."""
    return np.empty(N_SCRATCH_F), np.empty(N_SCRATCH_I, np.int64)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _contact_block(fb, nc, d, kn, kt, gn_meff, mu, hertz, rognon, n_a, dt, update_hist, f_sat):
    """Contact law Eqs. (1)-(2) (+ saturated vdW ``f_sat`` or Rognon Eq. (4)) for the ``nc``
    touching pairs of the contact block: reads the C_DX ... C_HZ fields, writes C_FX ... C_TZ
    and the spring C_HX ... C_HZ.  No gathers, scatters or reductions: a SIMD loop."""
    rad = 0.5 * d
    for c in range(nc):
        dx = fb[C_DX * BLOCK + c]
        dy = fb[C_DY * BLOCK + c]
        dz = fb[C_DZ * BLOCK + c]
        r = math.sqrt(fb[C_R2 * BLOCK + c])
        rinv = 1.0 / r
        nx = dx * rinv
        ny = dy * rinv
        nz = dz * rinv
        delta = d - r
        vrx = fb[C_VX * BLOCK + c]
        vry = fb[C_VY * BLOCK + c]
        vrz = fb[C_VZ * BLOCK + c]
        vn = vrx * nx + vry * ny + vrz * nz
        fac = 1.0
        if hertz:
            fac = math.sqrt(0.25 * delta * d)
        fc = fac * (kn * delta - gn_meff * vn)  # Eq. (1), along n (on i)
        wsx = rad * fb[C_WX * BLOCK + c]
        wsy = rad * fb[C_WY * BLOCK + c]
        wsz = rad * fb[C_WZ * BLOCK + c]
        # tangential velocity at the contact point: v_t - (w_sum x n)
        vtx = vrx - vn * nx - (wsy * nz - wsz * ny)
        vty = vry - vn * ny - (wsz * nx - wsx * nz)
        vtz = vrz - vn * nz - (wsx * ny - wsy * nx)
        hx = fb[C_HX * BLOCK + c]
        hy = fb[C_HY * BLOCK + c]
        hz = fb[C_HZ * BLOCK + c]
        if update_hist:
            hx += vtx * dt
            hy += vty * dt
            hz += vtz * dt
        hn = hx * nx + hy * ny + hz * nz  # keep u_t in the tangent plane
        hx -= hn * nx
        hy -= hn * ny
        hz -= hn * nz
        ktf = fac * kt
        ftx = -ktf * hx  # Eq. (2), gamma_t = 0
        fty = -ktf * hy
        ftz = -ktf * hz
        ft2 = ftx * ftx + fty * fty + ftz * ftz
        fmax = mu * abs(fc)
        if ft2 > fmax * fmax:  # Coulomb limit (a select in the SIMD loop)
            sc = fmax / math.sqrt(ft2)
            hx *= sc
            hy *= sc
            hz *= sc
            ftx *= sc
            fty *= sc
            ftz *= sc
        fn = fc + f_sat
        if rognon:
            fn -= math.sqrt(4.0 * kn * n_a * delta)  # Eq. (4)
        fb[C_HX * BLOCK + c] = hx
        fb[C_HY * BLOCK + c] = hy
        fb[C_HZ * BLOCK + c] = hz
        fb[C_FX * BLOCK + c] = fn * nx + ftx
        fb[C_FY * BLOCK + c] = fn * ny + fty
        fb[C_FZ * BLOCK + c] = fn * nz + ftz
        # torque on i and on j: -R n x F_t (F_t acting on i)
        fb[C_TX * BLOCK + c] = -rad * (ny * ftz - nz * fty)
        fb[C_TY * BLOCK + c] = -rad * (nz * ftx - nx * ftz)
        fb[C_TZ * BLOCK + c] = -rad * (nx * fty - ny * ftx)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _vdw_block(fb, nv, ham, d, s_min, s_max):
    """vdW force Eq. (3) (saturated below ``s_min``, zero from ``s_max``) of the ``nv``
    non-touching pairs of the vdW block: reads V_DX ... V_R2, writes V_FX ... V_FZ.  A SIMD
    loop."""
    d6 = d * d * d * d * d * d
    for c in range(nv):
        r = math.sqrt(fb[V_OFF + V_R2 * BLOCK + c])
        rinv = 1.0 / r
        s = r - d
        fn = 0.0
        if s < s_max:
            if s < s_min:
                s = s_min
            a = s + 2.0 * d
            b = s + d
            fn = -(ham * d6 / (6.0 * s * s * a * a * b * b * b))  # Eq. (3)
        fb[V_OFF + V_FX * BLOCK + c] = fn * (fb[V_OFF + V_DX * BLOCK + c] * rinv)
        fb[V_OFF + V_FY * BLOCK + c] = fn * (fb[V_OFF + V_DY * BLOCK + c] * rinv)
        fb[V_OFF + V_FZ * BLOCK + c] = fn * (fb[V_OFF + V_DZ * BLOCK + c] * rinv)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _add_virial(acc, s00, s01, s02, s10, s11, s12, s20, s21, s22):
    """Add the nine virial sums of a pair loop to the ``ACC_CONTACT`` block of ``acc``
    (row-major r_a F_b)."""
    acc[ACC_CONTACT + 0] += s00
    acc[ACC_CONTACT + 1] += s01
    acc[ACC_CONTACT + 2] += s02
    acc[ACC_CONTACT + 3] += s10
    acc[ACC_CONTACT + 4] += s11
    acc[ACC_CONTACT + 5] += s12
    acc[ACC_CONTACT + 6] += s20
    acc[ACC_CONTACT + 7] += s21
    acc[ACC_CONTACT + 8] += s22


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _vdw_scatter(fb, ib, nv, force, do_acc, s00, s01, s02, s10, s11, s12, s20, s21, s22):
    """Scatter the forces of the ``nv`` pairs of the evaluated vdW block (:func:`_vdw_block`)
    to ``force`` (+ on i, - on j) and, if ``do_acc``, add their virial r_ij F_ij to the nine
    running sums ``s00 ... s22``, which are returned (kept in registers by the callers, the
    near and the far pair loop)."""
    for c in range(nv):
        i = ib[3 * BLOCK + c]
        j = ib[4 * BLOCK + c]
        fx = fb[V_OFF + V_FX * BLOCK + c]
        fy = fb[V_OFF + V_FY * BLOCK + c]
        fz = fb[V_OFF + V_FZ * BLOCK + c]
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        force[j, 0] -= fx
        force[j, 1] -= fy
        force[j, 2] -= fz
        if do_acc:
            dx = fb[V_OFF + V_DX * BLOCK + c]
            dy = fb[V_OFF + V_DY * BLOCK + c]
            dz = fb[V_OFF + V_DZ * BLOCK + c]
            s00 += dx * fx
            s01 += dx * fy
            s02 += dx * fz
            s10 += dy * fx
            s11 += dy * fy
            s12 += dy * fz
            s20 += dz * fx
            s21 += dz * fy
            s22 += dz * fz
    return s00, s01, s02, s10, s11, s12, s20, s21, s22


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def pair_rows(nl_start, n, pi):
    """Row (particle ``i``) of every listed pair: ``pi[k] = i`` for ``nl_start[i] <= k <
    nl_start[i + 1]`` (the flat pair loop of :func:`_pair_forces` reads it)."""
    _check_csr(nl_start, n, pi.shape[0])
    for i in range(n):
        for k in range(nl_start[i], nl_start[i + 1]):
            pi[k] = i


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _pair_forces(
    pos, vel, omega, nl_start, nl_j, hist, fl_start, fl_j, L, offset, gdot, prm, dt,
    update_hist, force, torque, acc, do_acc, fb, ib, pi, fpi,
):
    """:func:`compute_forces` without zeroing ``force`` and ``torque`` first (they are added
    to); ``fb``, ``ib``: scratch arrays from :func:`pair_scratch`; ``pi``, ``fpi``: the row of
    every pair of the near and of the far list (:func:`pair_rows`, valid for these lists: the
    caller keeps them up to date).

    The far list (vdW only, no contact can occur in it) goes through the lean
    :func:`_far_forces`; the near list is taken in chunks of :data:`BLOCK` pairs in list
    order.  A branch-free scan of a
    chunk computes every separation (minimum image, r^2) and collects the touching pairs and
    the other pairs inside the vdW range; the touching pairs' data are gathered into the
    contact block, evaluated by a SIMD loop (:func:`_contact_block`) and scattered back, then
    the same for the vdW block (:func:`_vdw_block`).  Forces are summed in a different order
    than pair by pair, so results agree with a single scalar loop to round-off; the springs
    are bit-identical.
    """
    if fb.shape[0] < N_SCRATCH_F or ib.shape[0] < N_SCRATCH_I:
        raise ValueError("pair loop: scratch arrays shorter than N_SCRATCH_F / N_SCRATCH_I")
    n = pos.shape[0]
    m = nl_start[n]
    if pi.shape[0] < m:
        raise ValueError("pair loop: pair-row array shorter than the pair list")
    if fpi.shape[0] < fl_start[n]:
        raise ValueError("pair loop: far pair-row array shorter than the far pair list")
    d = prm[P_DIAM]
    d2 = d * d
    coh = int(prm[P_COH])
    ham = prm[P_HAM]
    s_min = prm[P_SMIN]
    s_max = prm[P_SMAX]
    kn = prm[P_KN]
    kt = prm[P_KT]
    gn_meff = prm[P_GN] * prm[P_MEFF]
    mu = prm[P_MU]
    hertz = prm[P_HERTZ] > 0.5
    rognon = coh == COH_ROGNON
    n_a = prm[P_NA]
    vdw = coh == COH_VDW and ham > 0.0
    rc2 = d2
    f_sat = 0.0
    if vdw:
        rc2 = (d + s_max) * (d + s_max)
        # a touching pair (gap s < 0 < s_min) feels the saturated vdW force of Eq. (3)
        f_sat = vdw_force(s_min, ham, d, s_min, s_max)
    min_r2 = d2
    s00 = 0.0
    s01 = 0.0
    s02 = 0.0
    s10 = 0.0
    s11 = 0.0
    s12 = 0.0
    s20 = 0.0
    s21 = 0.0
    s22 = 0.0
    for k0 in range(0, m, BLOCK):
        nq = min(BLOCK, m - k0)
        # ---- scan: separations; every pair is written to the next free slot of both
        # blocks, and the slot counts advance only for the touching (contact block) or the
        # other pairs inside r_c (vdW block): a compaction without branches
        nc = 0
        nv = 0
        for q in range(nq):
            k = k0 + q
            i = pi[k]
            j = nl_j[k]
            dx, dy, dz = min_image(pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1],
                                   pos[i, 2] - pos[j, 2], L, offset)
            r2 = dx * dx + dy * dy + dz * dz
            fb[C_DX * BLOCK + nc] = dx
            fb[C_DY * BLOCK + nc] = dy
            fb[C_DZ * BLOCK + nc] = dz
            fb[C_R2 * BLOCK + nc] = r2
            ib[nc] = k
            ib[BLOCK + nc] = i
            ib[2 * BLOCK + nc] = j
            t_c = int(r2 < d2)
            nc += t_c
            if vdw:  # (d <= r_c: a touching pair is inside r_c too)
                fb[V_OFF + V_DX * BLOCK + nv] = dx
                fb[V_OFF + V_DY * BLOCK + nv] = dy
                fb[V_OFF + V_DZ * BLOCK + nv] = dz
                fb[V_OFF + V_R2 * BLOCK + nv] = r2
                ib[3 * BLOCK + nv] = i
                ib[4 * BLOCK + nv] = j
                nv += int(r2 < rc2) - t_c
            if r2 < min_r2:
                min_r2 = r2
        # ---- touching pairs: gather, contact law (SIMD), scatter
        for c in range(nc):
            k = ib[c]
            i = ib[BLOCK + c]
            j = ib[2 * BLOCK + c]
            fb[C_VX * BLOCK + c] = vel[i, 0] - vel[j, 0] + gdot * fb[C_DZ * BLOCK + c]
            fb[C_VY * BLOCK + c] = vel[i, 1] - vel[j, 1]
            fb[C_VZ * BLOCK + c] = vel[i, 2] - vel[j, 2]
            fb[C_WX * BLOCK + c] = omega[i, 0] + omega[j, 0]
            fb[C_WY * BLOCK + c] = omega[i, 1] + omega[j, 1]
            fb[C_WZ * BLOCK + c] = omega[i, 2] + omega[j, 2]
            fb[C_HX * BLOCK + c] = hist[k, 0]
            fb[C_HY * BLOCK + c] = hist[k, 1]
            fb[C_HZ * BLOCK + c] = hist[k, 2]
        if update_hist:  # no spring where not touching (the touching pairs' are stored below)
            for k in range(k0, k0 + nq):
                hist[k, 0] = 0.0
                hist[k, 1] = 0.0
                hist[k, 2] = 0.0
        if nc > 0:
            _contact_block(fb, nc, d, kn, kt, gn_meff, mu, hertz, rognon, n_a, dt,
                           update_hist, f_sat)
            for c in range(nc):
                k = ib[c]
                i = ib[BLOCK + c]
                j = ib[2 * BLOCK + c]
                fx = fb[C_FX * BLOCK + c]
                fy = fb[C_FY * BLOCK + c]
                fz = fb[C_FZ * BLOCK + c]
                tx = fb[C_TX * BLOCK + c]
                ty = fb[C_TY * BLOCK + c]
                tz = fb[C_TZ * BLOCK + c]
                force[i, 0] += fx
                force[i, 1] += fy
                force[i, 2] += fz
                force[j, 0] -= fx
                force[j, 1] -= fy
                force[j, 2] -= fz
                torque[i, 0] += tx
                torque[i, 1] += ty
                torque[i, 2] += tz
                torque[j, 0] += tx
                torque[j, 1] += ty
                torque[j, 2] += tz
                if update_hist:
                    hist[k, 0] = fb[C_HX * BLOCK + c]
                    hist[k, 1] = fb[C_HY * BLOCK + c]
                    hist[k, 2] = fb[C_HZ * BLOCK + c]
                if do_acc:
                    dx = fb[C_DX * BLOCK + c]
                    dy = fb[C_DY * BLOCK + c]
                    dz = fb[C_DZ * BLOCK + c]
                    s00 += dx * fx
                    s01 += dx * fy
                    s02 += dx * fz
                    s10 += dy * fx
                    s11 += dy * fy
                    s12 += dy * fz
                    s20 += dz * fx
                    s21 += dz * fy
                    s22 += dz * fz
        # ---- other pairs inside the vdW range: gather, Eq. (3) (SIMD), scatter
        if nv > 0:
            _vdw_block(fb, nv, ham, d, s_min, s_max)
            s00, s01, s02, s10, s11, s12, s20, s21, s22 = _vdw_scatter(
                fb, ib, nv, force, do_acc, s00, s01, s02, s10, s11, s12, s20, s21, s22)
    if vdw and fl_start[n] > 0:
        s00, s01, s02, s10, s11, s12, s20, s21, s22 = _far_forces(
            pos, fl_j, fpi, fl_start[n], L, offset, ham, d, s_min, s_max, force, do_acc, fb, ib,
            s00, s01, s02, s10, s11, s12, s20, s21, s22)
    if do_acc:
        _add_virial(acc, s00, s01, s02, s10, s11, s12, s20, s21, s22)
    if min_r2 < d2:
        return d - math.sqrt(min_r2)
    return 0.0


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _far_forces(pos, fl_j, fpi, mf, L, offset, ham, d, s_min, s_max, force, do_acc, fb, ib,
                s00, s01, s02, s10, s11, s12, s20, s21, s22):
    """vdW forces Eq. (3) of the ``mf`` pairs of the far list (none of them touches: no
    contact law, no spring, see :func:`build_neighbor_list`), added to ``force``; if
    ``do_acc`` their virial is added to the running sums ``s00 ... s22`` of the near loop,
    which are returned (:func:`_vdw_scatter`).  The list is taken in chunks of :data:`BLOCK`
    pairs (``fpi``: the row of every far pair): a branch-free scan (minimum image, r^2)
    compacts the pairs inside ``d + s_max`` into the vdW block, :func:`_vdw_block` evaluates
    it (SIMD), the forces are scattered (the alternatives timed: docs/validation/dem.md, Speed)."""
    rc2 = (d + s_max) * (d + s_max)
    for k0 in range(0, mf, BLOCK):
        nq = min(BLOCK, mf - k0)
        nv = 0
        for q in range(nq):
            k = k0 + q
            i = fpi[k]
            j = fl_j[k]
            dx, dy, dz = min_image(pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1],
                                   pos[i, 2] - pos[j, 2], L, offset)
            r2 = dx * dx + dy * dy + dz * dz
            fb[V_OFF + V_DX * BLOCK + nv] = dx
            fb[V_OFF + V_DY * BLOCK + nv] = dy
            fb[V_OFF + V_DZ * BLOCK + nv] = dz
            fb[V_OFF + V_R2 * BLOCK + nv] = r2
            ib[3 * BLOCK + nv] = i
            ib[4 * BLOCK + nv] = j
            nv += int(r2 < rc2)
        if nv > 0:
            _vdw_block(fb, nv, ham, d, s_min, s_max)
            s00, s01, s02, s10, s11, s12, s20, s21, s22 = _vdw_scatter(
                fb, ib, nv, force, do_acc, s00, s01, s02, s10, s11, s12, s20, s21, s22)
    return s00, s01, s02, s10, s11, s12, s20, s21, s22


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def run_steps(
    pos, vel, omega, force, torque, disp,
    nl_start, nl_j, hist, fl_start, fl_j, nb_start, nb_j, nb_hist, nbf_start, nbf_j,
    head, nxt, stamp, L, ncell, r_list, r_near, skin, gdot, prm, dt, n_steps, sf, acc,
    overlap_limit, vel_limit, acc_every,
):
    """Integrate ``n_steps`` velocity-Verlet steps of sheared (LE) dynamics.

    The pairs are held in the near list (``nl_start``, ``nl_j``, ``hist``) and the far list
    (``fl_start``, ``fl_j``) of :func:`build_neighbor_list` (range ``r_near``, which must be
    at most ``d + skin`` for the far pairs to be unable to touch: :func:`near_range`); the
    builds write into ``nb_*`` / ``nbf_*`` and are copied over.

    ``sf`` holds the float state ``[time, offset, time_of_last_build, max_speed,
    max_displacement_since_build, step_counter]`` and is updated in place.  The contact virial
    and kinetic stress of every ``acc_every``-th step (by the global step counter) are added
    to ``acc`` (stress is correlated over many steps, so sub-sampling loses nothing).
    The Verlet list is rebuilt when ``2 max|non-affine displacement| + gdot r_list t_since``
    could exceed ``skin`` within the next step.

    Returns
    -------
    status, steps_done, n_rebuilds, needed_capacity, max_delta
        ``status`` is OK, NEED_CAPACITY (enlarge ``nl_j``/``hist`` and the build arrays
        ``nb_j``/``nb_hist`` to ``needed_capacity`` and call again; the state is consistent
        and no pair was dropped), NEED_FAR_CAPACITY (the same for ``fl_j`` and ``nbf_j``),
        OVERLAP_BLOWUP, VELOCITY_BLOWUP (a speed above
        ``vel_limit`` or not finite: ``sf[SF_VMAX]`` is then ``inf``) or BAD_POSITION (a position
        not finite or outside the box at a list build; ``needed_capacity`` is then the
        particle's index).

    Raises
    ------
    ValueError
        If the arrays do not have the lengths the kernel indexes (``sf`` of :data:`N_SF`
        entries, e.g. a checkpoint from an older layout; cell arrays for ``ncell``; build
        arrays), before anything is written.
    """
    n = pos.shape[0]
    if sf.shape[0] < N_SF:
        raise ValueError("run_steps: sf must hold N_SF = 6 entries [time, offset, t_build, "
                         "max speed, max displacement, step counter]")
    _check_pair_arrays(pos, vel, omega, nl_start, nl_j, hist, fl_start, fl_j, prm, force,
                       torque, acc)
    if disp.shape[0] != n or disp.shape[1] < 3:
        raise ValueError("run_steps: disp must have shape (N, 3)")
    if nb_start.shape[0] < n + 1 or nb_hist.shape[1] < 3 or nbf_start.shape[0] < n + 1:
        raise ValueError("run_steps: build arrays nb_start, nbf_start (N + 1) / nb_hist (cap, 3) "
                         "too small")
    if not (r_near > 0.0 and r_near <= r_list and r_near <= prm[P_DIAM] + skin):
        raise ValueError("run_steps: need 0 < r_near <= min(r_list, d + skin) (near_range)")
    nc3 = ncell * ncell * ncell
    if ncell < 1 or head.shape[0] < nc3 or stamp.shape[0] < nc3 or nxt.shape[0] < n:
        raise ValueError("run_steps: cell arrays shorter than ncell**3 (head, stamp) or N (nxt)")
    if acc_every < 1:
        raise ValueError("run_steps: acc_every must be >= 1")
    # pairs the list can hold: the build writes into nb_*, the copy into nl_j / hist
    cap = min(min(nl_j.shape[0], hist.shape[0]), min(nb_j.shape[0], nb_hist.shape[0]))
    capf = min(fl_j.shape[0], nbf_j.shape[0])
    mass = prm[P_MASS]
    inv_m = 1.0 / mass
    inv_i = 1.0 / prm[P_INERTIA]
    drag = prm[P_DRAG]
    half_dt = 0.5 * dt
    halfL = 0.5 * L
    damp = 1.0
    if drag > 0.0:
        damp = 1.0 / (1.0 + drag * half_dt)
    rebuilds = 0
    max_delta = 0.0
    vmax = sf[SF_VMAX]
    fb, ib = pair_scratch()
    pi = np.empty(min(nl_j.shape[0], hist.shape[0]), np.int64)  # row of every near pair
    pair_rows(nl_start, n, pi)
    fpi = np.empty(fl_j.shape[0], np.int64)  # row of every far pair
    pair_rows(fl_start, n, fpi)
    for step in range(n_steps):
        # ---- list validity over the coming step (sf[SF_MAX_DISP]: max |disp| after the
        # last drift).
        # Rebuilt before any step after which 2 D + |gdot| r_list t_since could exceed the
        # skin: no pair outside the lists comes within r_list - skin = r_cut, and no far
        # pair (farther than r_near = d + skin at the build) reaches contact before the next
        # build (the proof is in build_neighbor_list).
        tsb = sf[SF_TIME] - sf[SF_LAST_BUILD] + dt
        worst = 2.0 * (sf[SF_MAX_DISP] + 1.5 * vmax * dt) + abs(gdot) * r_list * tsb
        if worst > skin:
            m, mf = build_neighbor_list(
                pos, L, sf[SF_OFFSET], r_list, r_near, ncell, head, nxt, stamp,
                nl_start, nl_j, hist, nb_start, nb_j, nb_hist, nbf_start, nbf_j,
            )
            if m < 0:
                return BAD_POSITION, step, rebuilds, -1 - m, max_delta
            if m > cap:
                return NEED_CAPACITY, step, rebuilds, m, max_delta
            if mf > capf:
                return NEED_FAR_CAPACITY, step, rebuilds, mf, max_delta
            for i in range(n + 1):
                nl_start[i] = nb_start[i]
                fl_start[i] = nbf_start[i]
            for k in range(m):
                nl_j[k] = nb_j[k]
                hist[k, 0] = nb_hist[k, 0]
                hist[k, 1] = nb_hist[k, 1]
                hist[k, 2] = nb_hist[k, 2]
            for k in range(mf):
                fl_j[k] = nbf_j[k]
            for i in range(n):
                disp[i, 0] = 0.0
                disp[i, 1] = 0.0
                disp[i, 2] = 0.0
            pair_rows(nl_start, n, pi)
            pair_rows(fl_start, n, fpi)
            sf[SF_LAST_BUILD] = sf[SF_TIME]
            sf[SF_MAX_DISP] = 0.0
            rebuilds += 1
        # ---- first half kick, drift (affine streaming + peculiar), LE shift, wrap; one pass
        off = sf[SF_OFFSET] + gdot * L * dt
        off -= L * math.floor(off / L)
        sf[SF_OFFSET] = off
        sf[SF_TIME] += dt
        vmax2 = 0.0
        md2 = 0.0
        for i in range(n):
            cz = (vel[i, 2] + half_dt * force[i, 2] * inv_m) * damp
            cx = (vel[i, 0] + half_dt * (force[i, 0] * inv_m - gdot * cz)) * damp
            cy = (vel[i, 1] + half_dt * force[i, 1] * inv_m) * damp
            vel[i, 0] = cx
            vel[i, 1] = cy
            vel[i, 2] = cz
            omega[i, 0] = (omega[i, 0] + half_dt * torque[i, 0] * inv_i) * damp
            omega[i, 1] = (omega[i, 1] + half_dt * torque[i, 1] * inv_i) * damp
            omega[i, 2] = (omega[i, 2] + half_dt * torque[i, 2] * inv_i) * damp
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            force[i, 2] = 0.0
            torque[i, 0] = 0.0
            torque[i, 1] = 0.0
            torque[i, 2] = 0.0
            q = cx * cx + cy * cy + cz * cz
            if q > vmax2:
                vmax2 = q
            elif math.isnan(q):  # NaN fails every comparison: report it as a speed blow-up
                vmax2 = math.inf
            z = pos[i, 2]
            x = pos[i, 0] + (cx + gdot * (z + 0.5 * cz * dt - halfL)) * dt
            y = pos[i, 1] + cy * dt
            z += cz * dt
            d0 = disp[i, 0] + cx * dt
            d1 = disp[i, 1] + cy * dt
            d2 = disp[i, 2] + cz * dt
            disp[i, 0] = d0
            disp[i, 1] = d1
            disp[i, 2] = d2
            q = d0 * d0 + d1 * d1 + d2 * d2
            if q > md2:
                md2 = q
            if z >= L:
                z -= L
                x -= off
            elif z < 0.0:
                z += L
                x += off
            if x >= L or x < 0.0:  # |x| < 2 L normally; floor also ends for inf (gives NaN)
                x -= L * math.floor(x / L)
            if y >= L:
                y -= L
            elif y < 0.0:
                y += L
            if z >= L:  # round-off at the upper edge
                z -= L
                x -= off
                while x < 0.0:
                    x += L
            if x >= L:
                x = 0.0
            pos[i, 0] = x
            pos[i, 1] = y
            pos[i, 2] = z
        vmax = math.sqrt(vmax2)
        sf[SF_VMAX] = vmax
        sf[SF_MAX_DISP] = math.sqrt(md2)
        if not (vmax < vel_limit):
            return VELOCITY_BLOWUP, step, rebuilds, 0, max_delta
        # ---- forces at the new positions (stresses accumulated every acc_every-th step)
        do_acc = int(sf[SF_STEP]) % acc_every == 0
        sf[SF_STEP] += 1.0
        md = _pair_forces(
            pos, vel, omega, nl_start, nl_j, hist, fl_start, fl_j, L, off, gdot, prm, dt, True,
            force, torque, acc, do_acc, fb, ib, pi, fpi,
        )
        if md > max_delta:
            max_delta = md
        if md > overlap_limit:
            return OVERLAP_BLOWUP, step + 1, rebuilds, 0, max_delta
        # ---- second half kick and kinetic stress
        if not do_acc:
            for i in range(n):
                vel[i, 2] = (vel[i, 2] + half_dt * force[i, 2] * inv_m) * damp
                vel[i, 0] = (vel[i, 0] + half_dt * (force[i, 0] * inv_m - gdot * vel[i, 2])) * damp
                vel[i, 1] = (vel[i, 1] + half_dt * force[i, 1] * inv_m) * damp
                omega[i, 0] = (omega[i, 0] + half_dt * torque[i, 0] * inv_i) * damp
                omega[i, 1] = (omega[i, 1] + half_dt * torque[i, 1] * inv_i) * damp
                omega[i, 2] = (omega[i, 2] + half_dt * torque[i, 2] * inv_i) * damp
            continue
        k00 = 0.0
        k01 = 0.0
        k02 = 0.0
        k11 = 0.0
        k12 = 0.0
        k22 = 0.0
        for i in range(n):
            cz = (vel[i, 2] + half_dt * force[i, 2] * inv_m) * damp
            cx = (vel[i, 0] + half_dt * (force[i, 0] * inv_m - gdot * cz)) * damp
            cy = (vel[i, 1] + half_dt * force[i, 1] * inv_m) * damp
            vel[i, 0] = cx
            vel[i, 1] = cy
            vel[i, 2] = cz
            omega[i, 0] = (omega[i, 0] + half_dt * torque[i, 0] * inv_i) * damp
            omega[i, 1] = (omega[i, 1] + half_dt * torque[i, 1] * inv_i) * damp
            omega[i, 2] = (omega[i, 2] + half_dt * torque[i, 2] * inv_i) * damp
            k00 += cx * cx
            k01 += cx * cy
            k02 += cx * cz
            k11 += cy * cy
            k12 += cy * cz
            k22 += cz * cz
        acc[ACC_KINETIC + 0] += mass * k00
        acc[ACC_KINETIC + 1] += mass * k01
        acc[ACC_KINETIC + 2] += mass * k02
        acc[ACC_KINETIC + 3] += mass * k01
        acc[ACC_KINETIC + 4] += mass * k11
        acc[ACC_KINETIC + 5] += mass * k12
        acc[ACC_KINETIC + 6] += mass * k02
        acc[ACC_KINETIC + 7] += mass * k12
        acc[ACC_KINETIC + 8] += mass * k22
        acc[ACC_COUNT] += 1.0
    return OK, n_steps, rebuilds, 0, max_delta


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def contact_statistics(pos, nl_start, nl_j, L, offset, diam, counts):
    """Contacts (overlap > 0) per particle in ``counts``; returns
    ``(n_contacts, n_extension, n_compression, sum_overlap)``.

    Extension quadrants: ``n_x n_z > 0``; compression: ``n_x n_z < 0`` (shear u_x = gdot z);
    pairs with ``n_x n_z = 0`` count half to each.  ``nl_start``, ``nl_j``: the near list
    (the far list holds no touching pair between valid builds, :func:`build_neighbor_list`).
    """
    n = pos.shape[0]
    if counts.shape[0] < n:
        raise ValueError("contact_statistics: counts must have N entries")
    _check_csr(nl_start, n, nl_j.shape[0])
    for i in range(n):
        counts[i] = 0
    nc = 0
    n_ext = 0.0
    n_com = 0.0
    sum_ov = 0.0
    d2 = diam * diam
    for i in range(n):
        for k in range(nl_start[i], nl_start[i + 1]):
            j = nl_j[k]
            dx, dy, dz = min_image(
                pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1], pos[i, 2] - pos[j, 2], L, offset
            )
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < d2:
                nc += 1
                counts[i] += 1
                counts[j] += 1
                sum_ov += diam - math.sqrt(r2)
                q = dx * dz
                if q > 0.0:
                    n_ext += 1.0
                elif q < 0.0:
                    n_com += 1.0
                else:
                    n_ext += 0.5
                    n_com += 0.5
    return nc, n_ext, n_com, sum_ov


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def z_profiles(pos, vel, L, diam, nbins, vprof, phiprof):
    """Mean peculiar x-velocity (by centre) and volume fraction (exact sphere-slab volumes) in
    ``nbins`` slabs across z."""
    n = pos.shape[0]
    if nbins < 1 or vprof.shape[0] < nbins or phiprof.shape[0] < nbins:
        raise ValueError("z_profiles: need nbins >= 1 and profile arrays of nbins entries")
    if vel.shape[0] < n:
        raise ValueError("z_profiles: vel must have N rows like pos")
    h = L / nbins
    cnt = np.zeros(nbins)
    for b in range(nbins):
        vprof[b] = 0.0
        phiprof[b] = 0.0
    rad = 0.5 * diam
    for i in range(n):
        z = pos[i, 2]
        if not (z >= 0.0 and z <= L):  # not finite or outside the box: no bin
            continue
        b = int(z / h)
        if b >= nbins:
            b = nbins - 1
        vprof[b] += vel[i, 0]
        cnt[b] += 1.0
        # volume of the sphere in each slab it cuts (periodic in z)
        lo = int(math.floor((z - rad) / h))
        hi = int(math.floor((z + rad) / h))
        for bb in range(lo, hi + 1):
            a = max(bb * h - z, -rad)
            c = min((bb + 1) * h - z, rad)
            if c > a:
                vol = math.pi * (rad * rad * (c - a) - (c * c * c - a * a * a) / 3.0)
                phiprof[bb % nbins] += vol
    slab = h * L * L
    for b in range(nbins):
        if cnt[b] > 0:
            vprof[b] /= cnt[b]
        phiprof[b] /= slab


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def elastic_energy(pos, nl_start, nl_j, hist, L, offset, prm):
    """Stored elastic energy of the normal springs plus tangential springs.

    Hookean: ``k_n delta^2 / 2``; Hertz: ``k_n sqrt(d/4) delta^(5/2) / (5/2)``;
    tangential ``f k_t |u_t|^2 / 2``.  vdW / Rognon potentials are not included.  The near
    list suffices: no pair of the far list touches (:func:`build_neighbor_list`).
    """
    n = pos.shape[0]
    d = prm[P_DIAM]
    kn = prm[P_KN]
    kt = prm[P_KT]
    hertz = prm[P_HERTZ] > 0.5
    _check_csr(nl_start, n, min(nl_j.shape[0], hist.shape[0]))
    e = 0.0
    for i in range(n):
        for k in range(nl_start[i], nl_start[i + 1]):
            j = nl_j[k]
            dx, dy, dz = min_image(
                pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1], pos[i, 2] - pos[j, 2], L, offset
            )
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            delta = d - r
            if delta > 0.0:
                u2 = hist[k, 0] ** 2 + hist[k, 1] ** 2 + hist[k, 2] ** 2
                if hertz:
                    e += kn * math.sqrt(0.25 * d) * delta ** 2.5 / 2.5
                    e += 0.5 * kt * math.sqrt(0.25 * delta * d) * u2
                else:
                    e += 0.5 * kn * delta * delta + 0.5 * kt * u2
    return e


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def random_sequential_packing(n, L, diam, seed, max_tries):
    """Random non-overlapping (hard-sphere) positions by random sequential addition in a cubic
    periodic box, using a cell grid; returns (positions, number placed)."""
    np.random.seed(seed)
    pos = np.zeros((n, 3))
    ncell = max(1, int(L / diam))
    cs = L / ncell
    head = -np.ones(ncell * ncell * ncell, np.int64)
    nxt = -np.ones(n, np.int64)
    d2 = diam * diam
    placed = 0
    tries = 0
    while placed < n and tries < max_tries:
        tries += 1
        x = np.random.random() * L
        y = np.random.random() * L
        z = np.random.random() * L
        cx = min(int(x / cs), ncell - 1)
        cy = min(int(y / cs), ncell - 1)
        cz = min(int(z / cs), ncell - 1)
        ok = True
        for a in range(-1, 2):
            if not ok:
                break
            for b in range(-1, 2):
                if not ok:
                    break
                for c in range(-1, 2):
                    cc = (((cz + a) % ncell) * ncell + ((cy + b) % ncell)) * ncell + ((cx + c) % ncell)
                    j = head[cc]
                    while j >= 0:
                        dx = x - pos[j, 0]
                        dy = y - pos[j, 1]
                        dz = z - pos[j, 2]
                        dx -= L * math.floor(dx / L + 0.5)
                        dy -= L * math.floor(dy / L + 0.5)
                        dz -= L * math.floor(dz / L + 0.5)
                        if dx * dx + dy * dy + dz * dz < d2:
                            ok = False
                            break
                        j = nxt[j]
                    if not ok:
                        break
        if ok:
            pos[placed, 0] = x
            pos[placed, 1] = y
            pos[placed, 2] = z
            cc = (cz * ncell + cy) * ncell + cx
            nxt[placed] = head[cc]
            head[cc] = placed
            placed += 1
    return pos, placed
