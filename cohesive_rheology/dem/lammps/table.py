"""Tabulated van der Waals force of Eq. (3) for LAMMPS ``pair_style table linear``.

LAMMPS's ``linear`` table stores ``F(r)/r`` at ``N`` points evenly spaced in ``r^2`` between the
inner bound ``r_lo`` and the cutoff, and interpolates linearly in ``r^2``.  When a section is
written with the ``RSQ`` keyword, the same ``N`` as ``pair_style table linear N`` and ``rhi``
equal to the cutoff, LAMMPS uses the file values directly (no spline resampling: ``match`` in
``pair_table.cpp``).  The force of Eq. (3) is split into two such sections overlaid with
``hybrid/overlay`` (see :class:`VdwTable`), every kink of the force on a node, with the spacing
chosen so that the relative force error stays below ``rel_tol`` (default 5e-4) everywhere.

:meth:`TablePiece.lookup` reproduces LAMMPS's lookup exactly, so the error can be measured
against :func:`vdw_force` without running LAMMPS; the tests also compare with LAMMPS's own
``pair_write`` output.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..scene import Scene

__all__ = ["TablePiece", "VdwTable", "vdw_force", "vdw_energy", "make_vdw_table", "R_INNER"]

#: Inner bound of the table, centre distance in d, per contact model: overlaps up to 0.1 d
#: (Hookean) or 0.25 d (Hertz, whose soft contacts under cohesion overlap more; 0.25 d is the
#: built-in engine's blow-up bound) are tabulated.  LAMMPS stops with "Pair distance < table
#: inner cutoff" beyond, which is a blow-up anyway.
R_INNER = {"hookean": 0.9, "hertz": 0.75}


def vdw_force(r: np.ndarray, scene: Scene, s_sat: float | None = None) -> np.ndarray:
    """Normal van der Waals force of Eq. (3) between two spheres at centre distance ``r``.

    ``F = -A d^6 / (6 s^2 (s + 2d)^2 (s + d)^3)`` with the surface gap ``s = r - d``, saturated at
    ``s_min = theta d`` for ``s < s_min`` (overlap included) and zero for ``s > s_max``.
    Negative values attract.  Scaled units (d = 1).

    Parameters
    ----------
    r : array_like
        Centre-to-centre distance (units of d).
    scene : Scene
        Gives the Hamaker constant ``A`` (from Bo*), ``theta`` and ``s_max``.
    s_sat : float, optional
        Saturation gap to use instead of ``s_min`` (for the split tables).
    """
    d = scene.diameter
    a = scene.hamaker
    s = np.maximum(np.asarray(r, dtype=float) - d, scene.s_min if s_sat is None else s_sat)
    f = -a * d**6 / (6.0 * s**2 * (s + 2 * d) ** 2 * (s + d) ** 3)
    return np.where(np.asarray(r) - d > scene.s_max * d, 0.0, f)


def vdw_energy(r: np.ndarray, scene: Scene, s_sat: float | None = None) -> np.ndarray:
    """Potential of :func:`vdw_force` with ``U(d + s_max) = 0`` (so ``F = -dU/dr``).

    Hamaker's sphere-sphere potential ``U_H(s)`` (whose derivative is Eq. (3)) shifted to zero at
    the cutoff, continued linearly with slope ``-F(s_min)`` below ``s_min``.
    """
    d = scene.diameter
    a = scene.hamaker
    big_r = d / 2.0

    def u_h(s: np.ndarray) -> np.ndarray:
        rr = s + d
        return (
            -a
            / 6.0
            * (
                2 * big_r**2 / (rr**2 - 4 * big_r**2)
                + 2 * big_r**2 / rr**2
                + np.log((rr**2 - 4 * big_r**2) / rr**2)
            )
        )

    r = np.asarray(r, dtype=float)
    s_cut = scene.s_max * d
    s_min = scene.s_min if s_sat is None else s_sat
    s = r - d
    u = u_h(np.clip(s, s_min, s_cut)) - u_h(np.asarray(s_cut))
    f_sat = vdw_force(np.asarray(d + s_min), scene, s_sat)
    u = np.where(s < s_min, u - f_sat * (s - s_min), u)
    return np.where(s > s_cut, 0.0, u)


@dataclass(frozen=True)
class TablePiece:
    """One ``pair_style table linear`` section: ``n`` nodes evenly spaced in ``r^2``.

    Attributes
    ----------
    keyword : str
        Section name in the table file.
    n : int
        Number of nodes (``pair_style table linear n``).
    r_lo, r_hi : float
        Inner bound and cutoff (centre distance, units of d).
    r, energy, force : ndarray
        Nodes and tabulated values (force positive = repulsive, LAMMPS convention).
    """

    keyword: str
    n: int
    r_lo: float
    r_hi: float
    r: np.ndarray
    energy: np.ndarray
    force: np.ndarray

    @property
    def cutoff_str(self) -> str:
        """The cutoff exactly as written in the section header (LAMMPS needs rhi == cutoff)."""
        return f"{self.r_hi:.17g}"

    def section(self) -> str:
        """Text of this section of a LAMMPS table file."""
        import io

        buf = io.StringIO()
        buf.write(f"{self.keyword}\nN {self.n} RSQ {self.r_lo:.17g} {self.r_hi:.17g}\n\n")
        body = np.column_stack([np.arange(1, self.n + 1), self.r, self.energy, self.force])
        np.savetxt(buf, body, fmt=["%d", "%.16e", "%.16e", "%.16e"])
        return buf.getvalue()

    def lookup(self, r: np.ndarray) -> np.ndarray:
        """Force that LAMMPS's ``pair_style table linear`` returns at ``r`` for this section.

        Replicates ``PairTable::compute`` for ``LINEAR`` tables whose file values are used
        directly: ``F/r`` interpolated linearly in ``r^2`` between nodes; zero at and beyond
        the cutoff.
        """
        r = np.asarray(r, dtype=float)
        rsq = r * r
        inner_sq = self.r_lo**2
        delta = (self.r_hi**2 - inner_sq) / (self.n - 1)
        fr = self.force / self.r
        itab = np.clip(((rsq - inner_sq) / delta).astype(int), 0, self.n - 2)
        frac = (rsq - (inner_sq + itab * delta)) / delta
        g = fr[itab] + frac * (fr[itab + 1] - fr[itab])
        return np.where(rsq < self.r_hi**2, g * r, 0.0)


@dataclass(frozen=True)
class VdwTable:
    """Eq. (3) as two overlaid LAMMPS tables, ``NEAR + FAR``, with a bounded force error.

    A single table even in ``r^2`` would need the spacing set by the ``1/s^2`` curvature at
    ``s_min = theta d`` over the whole range (about 6e5 nodes, 50 MB).  The force is split at
    a gap ``s_split``: ``FAR`` is Eq. (3) saturated at ``s_split`` (smooth there, so a coarse
    table) and ``NEAR = F - FAR``, which vanishes for ``s >= s_split`` and is tabulated finely
    up to ``d + s_split`` only.  Each kink (``s_min``, ``s_split``, the cutoffs) sits on a node.

    Attributes
    ----------
    near, far : TablePiece
        The two sections.
    s_split : float
        Split gap (units of d).
    rel_err : float
        Largest relative error of ``near + far`` against Eq. (3) measured on a probe grid
        (20 points per cell around both kinks and 5e5 points over the whole range).
    """

    near: TablePiece
    far: TablePiece
    s_split: float
    rel_err: float

    @property
    def pieces(self) -> tuple[TablePiece, TablePiece]:
        return (self.near, self.far)

    def lookup(self, r: np.ndarray) -> np.ndarray:
        """Total force LAMMPS computes from both sections at centre distance ``r``."""
        return self.near.lookup(r) + self.far.lookup(r)

    def write(self, path: str | Path) -> Path:
        """Write both sections into one LAMMPS table file and return its path."""
        path = Path(path)
        with open(path, "w") as fh:
            fh.write(
                "# van der Waals force of Eq. (3) (Gu, Chialvo & Sundaresan 2014), written by "
                "cohesive_rheology\n"
                "# F = NEAR + FAR; saturated below s_min, cut at s_max; nodes even in r^2 (RSQ)\n"
                f"# max relative force error of the LAMMPS lookup: {self.rel_err:.3e}\n\n"
            )
            for p in self.pieces:
                fh.write(p.section())
                fh.write("\n")
        return path


def _piece(
    keyword: str, scene: Scene, s_kink: float, s_cut: float, h: float, r_inner: float, fn, en
) -> TablePiece:
    """Nodes even in r^2 with nodes exactly at ``d + s_kink`` and ``d + s_cut``."""
    d = scene.diameter
    a2 = (d + s_kink) ** 2
    b2 = (d + s_cut) ** 2
    m = max(int(math.ceil((b2 - a2) / (2.0 * (d + s_kink) * h))), 1)
    delta = (b2 - a2) / m
    k = int(math.ceil((a2 - r_inner**2) / delta))
    lo2 = a2 - k * delta
    n = k + m + 1
    rsq = lo2 + np.arange(n) * delta
    rsq[-1] = b2
    r = np.sqrt(rsq)
    f = fn(r)
    f[-1] = 0.0  # nothing acts at and beyond the cutoff node
    return TablePiece(keyword, n, math.sqrt(lo2), math.sqrt(b2), r, en(r), f)


def make_vdw_table(scene: Scene, rel_tol: float = 5e-4, r_inner: float | None = None) -> VdwTable:
    """Build the LAMMPS tables of Eq. (3) for ``scene`` with relative force error below ``rel_tol``.

    The node spacing near each kink follows from the linear-interpolation error
    ``~ (3/4) (h/s)^2`` of a ``1/s^2`` force, then is refined until the measured error is
    below ``rel_tol``.

    Parameters
    ----------
    scene : Scene
        ``cohesion="vdw"`` with ``bond > 0``.
    rel_tol : float
        Largest allowed relative force error (default 5e-4).
    r_inner : float, optional
        Inner bound of the tables (units of d; default :data:`R_INNER` of the contact model);
        overlaps beyond ``d - r_inner`` stop LAMMPS.
    """
    if scene.cohesion != "vdw" or scene.bond <= 0:
        raise ValueError(
            f"make_vdw_table needs cohesion='vdw' with bond > 0, got "
            f"cohesion={scene.cohesion!r}, bond={scene.bond}"
        )
    if not 0 < rel_tol < 0.1:
        raise ValueError(f"rel_tol must be in (0, 0.1), got {rel_tol}")
    if r_inner is None:
        r_inner = R_INNER[scene.contact]
    if not 0 < r_inner < scene.diameter:
        raise ValueError(f"r_inner must be in (0, d), got {r_inner}")
    s_min, s_max = scene.s_min, scene.s_max * scene.diameter
    # split where the node counts of the two sections balance (sqrt(s_min * range))
    s_split = min(max(math.sqrt(0.375 * s_min * scene.diameter), 20 * s_min), 0.5 * s_max)
    c = math.sqrt(rel_tol / 0.75) * 0.9
    err = math.inf
    for _ in range(8):
        near = _piece(
            "NEAR",
            scene,
            s_min,
            s_split,
            c * s_min,
            r_inner,
            lambda r: vdw_force(r, scene) - vdw_force(r, scene, s_split),
            lambda r: vdw_energy(r, scene) - vdw_energy(r, scene, s_split),
        )
        far = _piece(
            "FAR",
            scene,
            s_split,
            s_max,
            c * s_split,
            r_inner,
            lambda r: vdw_force(r, scene, s_split),
            lambda r: vdw_energy(r, scene, s_split),
        )
        tab = VdwTable(near, far, s_split, math.nan)
        err = _probe_error(tab, scene)
        if err <= rel_tol:
            return VdwTable(near, far, s_split, err)
        c /= 1.3
    raise RuntimeError(
        f"could not reach rel_tol={rel_tol} for the vdW table (last error {err:.2e})"
    )


def _probe_error(tab: VdwTable, scene: Scene) -> float:
    """Largest relative error of :meth:`VdwTable.lookup` against :func:`vdw_force`.

    Probes 20 points per cell over 2000 cells around each kink and 5e5 uniformly spaced points
    over ``[r_lo, d + s_max)``.  The last cell below the cutoff is excluded: there the force
    drops to zero at the cutoff node, an absolute error below ``F(s_max)``, about
    ``(theta / s_max)^2`` of the maximum force.
    """
    probes = []
    frac = (np.arange(20) + 0.5) / 20
    for piece, s_k in ((tab.near, scene.s_min), (tab.far, tab.s_split)):
        i_k = int(np.searchsorted(piece.r, scene.diameter + s_k))
        i0, i1 = max(i_k - 1000, 0), min(i_k + 1000, piece.n - 2)
        probes.append((piece.r[i0:i1, None] + frac * np.diff(piece.r)[i0:i1, None]).ravel())
    far = tab.far
    probes.append(np.linspace(far.r_lo, far.r[-2], 500_000))
    probe = np.concatenate(probes)
    probe = probe[probe < far.r[-2]]
    exact = vdw_force(probe, scene)
    got = tab.lookup(probe)
    return float(np.max(np.abs(got - exact) / np.abs(exact)))
