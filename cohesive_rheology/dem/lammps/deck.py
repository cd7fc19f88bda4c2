"""Translate a :class:`~cohesive_rheology.dem.scene.Scene` into a LAMMPS input deck.

The deck is a plain LAMMPS input file that runs the whole simulation by itself
(``lmp -in in.lammps`` or ``mpirun -n 4 lmp -in in.lammps``); the Python driver runs the same
file with ``-var shear_steps 0`` and then advances the shear in chunks.

Model translation (Sec. II of the paper; scaled units d = rho_s = k_n = 1, ``units lj``):

* Eqs. (1)-(2): ``pair_style gran/hooke/history`` (f = 1) or ``gran/hertz/history``.
  LAMMPS's normal force is ``[k_n delta - m_eff gamma_n v_n]`` times ``sqrt(delta R_i R_j /
  (R_i + R_j))`` for Hertz; for equal spheres of diameter d, ``R_i R_j / (R_i + R_j) = d/4``,
  so the factor is exactly ``f(delta d / 4) = sqrt(delta d / 4)`` of Eq. (1).  LAMMPS's
  ``gamma_n`` multiplies ``m_eff`` (units 1/time Hookean, 1/(time distance) Hertz), as in
  Eq. (1), so ``Scene.gamma_n`` is passed unchanged; ``gamma_t = 0`` with ``dampflag = 0``;
  ``k_t = (2/7) k_n``; the Coulomb limit ``mu |F_n|`` uses the normal contact force (spring plus
  dashpot), not the cohesive force, as in the paper.
* Eq. (3) van der Waals: ``pair_style table linear`` overlaid (``hybrid/overlay``), written by
  :mod:`.table` with relative force error below 2e-4.
* Eq. (4) Rognon: ``pair_style lepton`` with cutoff ``d`` (acts only in overlap), energy
  ``-(2/3) sqrt(4 k_n N_A) (d - r)^(3/2)`` whose derivative is exactly Eq. (4).
* Lees-Edwards shear: triclinic periodic box, ``fix deform xz erate gdot remap v`` and
  ``comm_modify vel yes`` (ghost atoms carry the image velocity jump), ``fix nve/sphere``.
* Eq. (5): ``compute temp/deform`` removes the streaming profile ``gdot (z - z_lo)``;
  ``compute pressure`` with it gives the full tensor (contact virial plus kinetic part).
* Z: ``compute contact/atom`` (neighbours with overlap); mean overlap and the smallest centre
  distance from ``compute pair/local dist cutoff radius``.

Time stepping: both engines use velocity Verlet with the dashpot seeing the half-step
velocity; a two-particle collision ends with the same velocities in both to round-off.  One
difference remains: ``fix deform`` changes the box at the end of a step, so LAMMPS computes the
forces of step n+1 with the Lees-Edwards image offset of step n (lag ``gdot L dt``).  That is a
constant shift of the image lattice, i.e. the same shear started a time step earlier; it leaves
the steady state unchanged, but it makes the two engines' trajectories of a sheared packing
part after one step (and then diverge chaotically).

Sign convention: LAMMPS shears with ``v_x = +gdot (z - z_lo)``; the tensor is kept as LAMMPS's
pressure tensor (compression positive), the same convention as the built-in engine and
:func:`~cohesive_rheology.dem.result.result_from_samples`, so ``tau = -P_xz > 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .table import VdwTable
from ..scene import Scene

__all__ = [
    "DeckOptions",
    "pair_commands",
    "write_data_file",
    "build_deck",
    "TS_FILE",
    "PROFILE_FILE",
    "TS_COLUMNS",
    "DECK_FILE",
    "TABLE_FILE",
    "DATA_FILE",
]

DECK_FILE = "in.lammps"
TABLE_FILE = "vdw.table"
DATA_FILE = "packing.data"
TS_FILE = "timeseries.dat"
PROFILE_FILE = "profiles.dat"

#: Columns of the time-series file after the time step (see :func:`build_deck`).
TS_COLUMNS = (
    "pxx",
    "pyy",
    "pzz",
    "pxy",
    "pxz",
    "pyz",  # LAMMPS pressure tensor (compute pressure)
    "kxx",
    "kyy",
    "kzz",
    "kxy",
    "kxz",
    "kyz",  # its kinetic part only (keyword ke)
    "contacts2",  # sum over atoms of contact/atom = 2 x contacts
    "z2_sum",
    "z2_n",  # sum of contact/atom over atoms with >= 2 contacts, and their number
    "ke_xx",
    "ke_yy",
    "ke_zz",  # kinetic-energy tensor of temp/deform: sum m v'_a v'_a
    "mean_dist",
    "min_dist",  # mean and smallest centre distance over contacts
)


@dataclass(frozen=True)
class DeckOptions:
    """Numerical settings of the LAMMPS deck that are not part of the physics.

    Attributes
    ----------
    shear_steps : int
        Steps of the shear part when the deck is run by hand.
    sample_every : int
        Steps between samples of the time series and the profiles.
    n_bins : int
        Bins across z for the velocity and volume-fraction profiles.
    skin : float
        Neighbour-list skin (units of d).
    prep : {"data", "lammps"}
        "data": read the packing from :data:`DATA_FILE` (written by :func:`write_data_file`);
        "lammps": random insertion at ``prep_phi0`` and frictionless compression in LAMMPS.
    prep_phi0 : float
        Volume fraction of the random insertion ("lammps" preparation).
    prep_steps : int
        Steps of the compression, followed by ``prep_steps // 2`` relaxation steps.
    """

    shear_steps: int = 10000
    sample_every: int = 100
    n_bins: int = 10  # the runner sets observables.n_profile_bins(L), as the built-in engine
    skin: float = 0.1
    prep: str = "data"
    prep_phi0: float = 0.3
    prep_steps: int = 20000


def pair_commands(
    scene: Scene, mu: float | None = None, table: VdwTable | None = None
) -> list[str]:
    """The ``pair_style`` / ``pair_coeff`` lines for ``scene`` (Eqs. (1)-(4)).

    Parameters
    ----------
    scene : Scene
        Contact and cohesion model.
    mu : float, optional
        Friction coefficient to use instead of ``scene.mu`` (0 during preparation).
    table : VdwTable, optional
        The tabulated Eq. (3) (:func:`.table.make_vdw_table`); needed with
        ``cohesion="vdw"``.  Its file is expected as :data:`TABLE_FILE` in the run directory.
    """
    mu = scene.mu if mu is None else mu
    gran = "gran/hooke/history" if scene.contact == "hookean" else "gran/hertz/history"
    gargs = (
        f"{scene.k_n:.17g} {scene.k_t:.17g} {scene.gamma_n:.17g} {scene.gamma_t:.17g} {mu:.17g} 0"
    )
    if scene.cohesion == "none" or scene.bond == 0.0:
        return [f"pair_style {gran} {gargs}", "pair_coeff * *"]
    if scene.cohesion == "vdw":
        if table is None:
            raise ValueError("a VdwTable is needed for cohesion='vdw'")
        nr, fr = table.near, table.far
        return [
            f"pair_style hybrid/overlay {gran} {gargs} table linear {nr.n} table linear {fr.n}",
            f"pair_coeff * * {gran}",
            f"pair_coeff * * table 1 {TABLE_FILE} {nr.keyword} {nr.cutoff_str}",
            f"pair_coeff * * table 2 {TABLE_FILE} {fr.keyword} {fr.cutoff_str}",
        ]
    if scene.cohesion == "rognon":
        c = math.sqrt(4.0 * scene.k_n * scene.n_a)
        d = scene.diameter
        return [
            f"pair_style hybrid/overlay {gran} {gargs} lepton {d:.17g}",
            f"pair_coeff * * {gran}",
            # E(r) = -(2/3) sqrt(4 k N_A) (d - r)^1.5
            # => F = -dE/dr = -sqrt(4 k N_A (d - r)), Eq. (4)
            f'pair_coeff * * lepton "-{2.0 / 3.0 * c:.17g}*({d:.17g}-r)^1.5"',
        ]
    raise ValueError(f"unknown cohesion {scene.cohesion!r}")


def write_data_file(path: str | Path, scene: Scene, positions: np.ndarray) -> Path:
    """Write a LAMMPS data file (``atom_style sphere``) with the packing ``positions``.

    Parameters
    ----------
    path : path
        File to write.
    scene : Scene
        Gives the cubic box edge ``L``, diameter and density.
    positions : ndarray, shape (N, 3)
        Centres in ``[0, L)^3`` (wrapped here).
    """
    pos = np.asarray(positions, dtype=float)
    n = scene.n_particles
    if pos.shape != (n, 3):
        raise ValueError(f"positions must have shape ({n}, 3), got {pos.shape}")
    L = scene.box_length
    pos = np.mod(pos, L)
    path = Path(path)
    with open(path, "w") as fh:
        fh.write(
            "cohesive_rheology packing (atom_style sphere: id type diameter density x y z)\n\n"
        )
        fh.write(f"{n} atoms\n1 atom types\n\n")
        fh.write(f"0 {L:.17g} xlo xhi\n0 {L:.17g} ylo yhi\n0 {L:.17g} zlo zhi\n")
        fh.write("0 0 0 xy xz yz\n\nAtoms # sphere\n\n")
        rows = np.column_stack(
            [
                np.arange(1, n + 1),
                np.ones(n),
                np.full(n, scene.diameter),
                np.full(n, scene.density),
                pos,
            ]
        )
        np.savetxt(fh, rows, fmt=["%d", "%d", "%.17g", "%.17g", "%.17g", "%.17g", "%.17g"])
    return path


def build_deck(
    scene: Scene, opts: DeckOptions, *, table: VdwTable | None = None, header: str = ""
) -> str:
    """The complete LAMMPS input deck for ``scene`` (text of :data:`DECK_FILE`).

    Parameters
    ----------
    scene : Scene
        State point and model.
    opts : DeckOptions
        Numerical settings.
    table : VdwTable, optional
        The tabulated Eq. (3), needed with ``cohesion="vdw"``.
    header : str
        Comment lines put on top (provenance).
    """
    if opts.prep not in ("data", "lammps"):
        raise ValueError(f"prep must be 'data' or 'lammps', got {opts.prep!r}")
    if scene.cohesion == "vdw" and scene.bond > 0 and table is None:
        raise ValueError("vdW cohesion needs the VdwTable (make_vdw_table)")
    L = scene.box_length
    n = scene.n_particles
    gdot = scene.shear_rate
    ns = int(opts.sample_every)
    lines: list[str] = []
    add = lines.append
    for h in header.strip().splitlines():
        add("# " + h if not h.startswith("#") else h)
    add(f"# Scene: {scene!r}")
    add("# Run by hand:  lmp -in in.lammps      or      mpirun -n 4 lmp -in in.lammps")
    add("# (from the PyPI wheel, lmp needs libmpi.so.12 of the mpich wheel on LD_LIBRARY_PATH;")
    add("#  the 'lmp' console script of the lammps wheel sets that itself)")
    add("")
    add(f"variable shear_steps index {int(opts.shear_steps)}")
    add(f"variable gdot equal {gdot:.17g}")
    add("")
    add("units lj")
    add("atom_style sphere")
    add("dimension 3")
    add("boundary p p p")
    add("newton on")
    add("comm_modify vel yes")
    add("atom_modify map array sort 1000 0.0")
    add("")
    if opts.prep == "data":
        add(f"read_data {DATA_FILE}")
    else:
        L0 = L * (scene.phi / opts.prep_phi0) ** (1.0 / 3.0)
        add("# --- preparation: random insertion, then frictionless compression to phi")
        add(f"region box prism 0 {L0:.17g} 0 {L0:.17g} 0 {L0:.17g} 0 0 0 units box")
        add("create_box 1 box")
        add(
            f"create_atoms 1 random {n} {scene.seed + 1} NULL "
            f"overlap {scene.diameter:.17g} maxtry 1000"
        )
        add(f"set type 1 diameter {scene.diameter:.17g}")
        add(f"set type 1 density {scene.density:.17g}")
    add(f"timestep {scene.dt:.17g}")
    add(f"neighbor {opts.skin:.17g} bin")
    add("neigh_modify delay 0 every 1 check yes")
    add("")
    if opts.prep == "lammps":
        # noncohesive, frictionless compression with viscous damping; then relax
        prep_scene = scene.replace(cohesion="none", bond=0.0) if scene.bond > 0 else scene
        for c in pair_commands(prep_scene, mu=0.0):
            add(c)
        add("fix integrate all nve/sphere")
        add("fix damp all viscous 0.2")
        add(
            f"fix compress all deform 1 x final 0 {L:.17g} y final 0 {L:.17g} "
            f"z final 0 {L:.17g} remap x"
        )
        add(f"run {int(opts.prep_steps)}")
        add("unfix compress")
        add(f"run {int(opts.prep_steps) // 2}")
        add("unfix damp")
        add("unfix integrate")
        add("")
    add("# --- contact law, Eqs. (1)-(2), and cohesion, Eq. (3) or (4)")
    for c in pair_commands(scene, table=table):
        add(c)
    add("")
    add("# --- start of shear: linear velocity profile matching the streaming profile of")
    add("#     fix deform (gdot (z - zlo)), no spin")
    add("reset_timestep 0")
    add("variable vramp atom v_gdot*(z-zlo)")
    add("velocity all set v_vramp 0.0 0.0 units box")
    add("set group all omega 0.0 0.0 0.0")
    add("fix integrate all nve/sphere")
    add("fix shear all deform 1 xz erate ${gdot} remap v flip yes")
    add("")
    add("# --- measurements: Eq. (5) with the streaming profile removed, Z, overlaps")
    add("compute tdef all temp/deform")
    add("compute pr all pressure tdef")
    add("compute prk all pressure tdef ke")
    add("compute cn all contact/atom")
    add("compute zs all reduce sum c_cn")
    add("variable cn2 atom c_cn*(c_cn>=2)")
    add("variable has2 atom c_cn>=2")
    add("compute z2 all reduce sum v_cn2 v_has2")
    add("compute pl all pair/local dist dx dz cutoff radius")
    add("compute dave all reduce ave c_pl[1] inputs local")
    add("compute dmin all reduce min c_pl[1] inputs local")
    add("thermo_modify temp tdef")
    add("thermo_style custom step c_pr[1] c_pr[2] c_pr[3] c_pr[5] c_tdef c_zs")
    add("thermo_modify norm no flush yes")
    add(f"thermo {max(ns * 50, 1000)}")
    add(
        f"fix ts all ave/time {ns} 1 {ns} c_pr[*] c_prk[*] c_zs c_z2[*] c_tdef[1] c_tdef[2] "
        f"c_tdef[3] c_dave c_dmin file {TS_FILE} format ' %.12g'"
    )
    add(f"compute layers all chunk/atom bin/1d z lower {1.0 / opts.n_bins:.17g} units reduced")
    add("variable vxp atom (vx-v_gdot*(z-zlo))")
    add(
        f"fix prof all ave/chunk {ns} 1 {ns} layers v_vxp density/number "
        f"file {PROFILE_FILE} format ' %.10g'"
    )
    add("")
    add('if "${shear_steps} > 0" then "run ${shear_steps}"')
    return "\n".join(lines) + "\n"
