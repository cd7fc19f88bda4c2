"""The physical inputs of one homogeneous-shear DEM run (Gu, Chialvo & Sundaresan 2014, Sec. II).

Scaled units throughout: particle diameter ``d = 1``, solid density ``rho_s = 1`` and normal
stiffness ``k_n = 1``.  For Hookean contact ``k_n`` is a force per length, so stresses are in
units of ``k_n / d``; for Hertzian contact ``k_n`` is a stress (Eq. (1) with ``f(x) = sqrt(x)``),
so stresses are in units of ``k_n``.  In both cases the scaled shear rate ``gamma_hat`` is the
shear rate in these units (``gamma_hat = gdot d / sqrt(k/(rho_s d))`` Hookean,
``gdot d / sqrt(k/rho_s)`` Hertz).

Geometry: a cubic periodic box, flow along x, gradient along z (Lees-Edwards boundaries in z),
vorticity along y, so that ``tau = sigma_xz`` as in the paper.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from ..checks import check_int, check_real

__all__ = ["Scene", "CONTACT_MODELS", "COHESION_MODELS", "PHI_MAX", "MIN_PARTICLES",
           "MAX_PARTICLES", "GAMMA_HAT_RANGE", "MU_MAX", "BOND_MAX", "MIN_DT_FRACTION",
           "DEFAULT_MAX_STEPS", "check_run_cost"]

CONTACT_MODELS = ("hookean", "hertz")
COHESION_MODELS = ("none", "vdw", "rognon")
PHI_MAX = 0.70
MIN_PARTICLES = 50
#: Largest N a Scene accepts (the built-in engine holds a few hundred bytes per particle and
#: pair; beyond this a run would not fit a workstation's memory).
MAX_PARTICLES = 10_000_000
#: Scaled shear rates a Scene accepts: the paper's runs span 3.2e-6 to 1e-1 (Fig. 9); below
#: the lower bound a run of one strain takes more than 1e9 steps, above 1 the particles cross
#: a diameter within a contact time.
GAMMA_HAT_RANGE = (1e-8, 1.0)
#: Largest friction coefficient a Scene accepts (the paper's sets: 0.1 to 0.5).
MU_MAX = 10.0
#: Largest Bo* a Scene accepts: the closures' domain ends at Bo* = 1.
BOND_MAX = 1.0
#: Smallest time step (fraction of the contact time t_c) a Scene accepts.
MIN_DT_FRACTION = 1e-4
#: Time steps beyond which :func:`check_run_cost` refuses a run unless the caller raises the
#: limit (``max_steps=``); 36 times the longest run in ``data/dem/`` (2.8e6 steps).
DEFAULT_MAX_STEPS = 1e8
#: Neighbour-list skin (in d) the built-in engine adds to the interaction range; used to check
#: that the box is large enough for a unique minimum image.
MIN_SKIN = 0.05


@dataclass(frozen=True)
class Scene:
    """One state point of homogeneous simple shear of monodisperse spheres (scaled units).

    Parameters
    ----------
    phi : float
        Solid volume fraction, ``0 < phi <= 0.70``.  The preparation reaches up to about 0.66.
    gamma_hat : float
        Scaled shear rate (> 0), ``gdot d / sqrt(k/(rho_s d))`` (Hookean) or
        ``gdot d / sqrt(k/rho_s)`` (Hertz).
    mu : float
        Interparticle friction coefficient (>= 0), Coulomb limit ``|F_t| <= mu |F_n|`` applied
        to the contact force of Eq. (1).
    contact : {"hookean", "hertz"}
        Spring-dashpot law, Eqs. (1)-(2): ``f(x) = 1`` (Hookean) or ``f(x) = sqrt(x)`` (Hertz).
    cohesion : {"none", "vdw", "rognon"}
        Cohesive force: none, van der Waals Eq. (3), or Rognon et al. Eq. (4) (Hookean only).
    bond : float
        Modified Bond number Bo* (>= 0) as defined in Sec. II for each model:
        Hookean + vdW ``A / (24 k theta^2 d^2)``; Hertz + vdW ``A / (24 k theta^2 d^3)``;
        Rognon ``N_A / (k d)``.  Must be 0 with ``cohesion="none"``.
    n_particles : int
        Number of spheres (>= 50).
    seed : int
        Seed of the random initial packing (>= 0); a scene is reproducible.
    restitution : float
        Normal restitution coefficient e in (0, 1] that fixes gamma_n (Sec. II).  For Hertz
        the same ``gamma_n / sqrt(k_n / m_eff)`` is used, so e then depends on impact velocity.
    dt_fraction : float
        Time step as a fraction of the binary collision time ``t_c`` (default 1/50), in (0, 0.5].
    theta : float
        ``s_min / d`` where the vdW force saturates (default 4e-5), in (0, 0.01].
    s_max : float
        vdW cutoff gap in units of d (default 0.25), ``theta < s_max <= 0.5``.
    kt_over_kn : float
        Tangential to normal stiffness ratio (default 2/7), in (0, 1].
    hertz_overlap_ref : float
        Reference overlap ``delta/d`` (default 0.01) at which the Hertz collision time, and so
        the time step, is evaluated: the Hertz contact stiffens as ``sqrt(delta)``.  Unused for
        Hookean contact.  In (0, 0.2].

    Notes
    -----
    All derived quantities (box size, mass, damping, ``t_c``, ``dt``, Hamaker constant,
    ``N_A``) are properties computed from these inputs, in scaled units.

    Examples
    --------
    >>> from cohesive_rheology.dem import Scene
    >>> sc = Scene(phi=0.6, gamma_hat=1e-3, n_particles=2000, seed=1)
    >>> round(sc.box_length, 3), round(sc.shear_rate, 6), sc.replace(seed=2).seed
    (12.04, 0.001, 2)
    """

    phi: float
    gamma_hat: float
    mu: float = 0.1
    contact: str = "hookean"
    cohesion: str = "none"
    bond: float = 0.0
    n_particles: int = 2000
    seed: int = 0
    restitution: float = 0.7
    dt_fraction: float = 1.0 / 50.0
    theta: float = 4e-5
    s_max: float = 0.25
    kt_over_kn: float = 2.0 / 7.0
    hertz_overlap_ref: float = 0.01

    # ------------------------------------------------------------------ validation
    def __post_init__(self) -> None:
        def setf(name: str, value: float) -> None:
            object.__setattr__(self, name, value)

        phi = check_real("phi", self.phi)
        if not 0.0 < phi <= PHI_MAX:
            raise ValueError(f"phi must be in (0, {PHI_MAX}], got {phi}")
        gamma_hat = check_real("gamma_hat", self.gamma_hat)
        if not GAMMA_HAT_RANGE[0] <= gamma_hat <= GAMMA_HAT_RANGE[1]:
            raise ValueError(f"gamma_hat must be in [{GAMMA_HAT_RANGE[0]:g}, "
                             f"{GAMMA_HAT_RANGE[1]:g}] (scaled shear rate), got {gamma_hat}")
        mu = check_real("mu", self.mu)
        if not 0.0 <= mu <= MU_MAX:
            raise ValueError(f"mu (friction coefficient) must be in [0, {MU_MAX:g}], got {mu}")
        if not isinstance(self.contact, str) or self.contact.lower() not in CONTACT_MODELS:
            raise ValueError(f"contact must be one of {CONTACT_MODELS}, got {self.contact!r}")
        if not isinstance(self.cohesion, str) or self.cohesion.lower() not in COHESION_MODELS:
            raise ValueError(f"cohesion must be one of {COHESION_MODELS}, got {self.cohesion!r}")
        contact = self.contact.lower()
        cohesion = self.cohesion.lower()
        bond = check_real("bond", self.bond)
        if not 0.0 <= bond <= BOND_MAX:
            raise ValueError(f"bond (Bo*) must be in [0, {BOND_MAX:g}] (the closures' domain), "
                             f"got {bond}")
        if cohesion == "none" and bond != 0.0:
            raise ValueError(
                f"bond={bond} given with cohesion='none'; choose cohesion='vdw' or 'rognon', "
                "or set bond=0 for the noncohesive model"
            )
        if cohesion == "rognon" and contact != "hookean":
            raise ValueError(
                "cohesion='rognon' (Eq. (4)) is defined in the paper for contact='hookean' only, "
                f"got contact={contact!r}"
            )
        n = check_int("n_particles", self.n_particles, "an integer")
        if not MIN_PARTICLES <= n <= MAX_PARTICLES:
            raise ValueError(f"n_particles must be in [{MIN_PARTICLES}, {MAX_PARTICLES}], got {n}")
        seed = check_int("seed", self.seed, "a non-negative integer")
        if not 0 <= seed < 2**32:
            raise ValueError(f"seed must be an integer in [0, 2**32), got {seed}")
        e = check_real("restitution", self.restitution)
        if not 0.0 < e <= 1.0:
            raise ValueError(f"restitution must be in (0, 1], got {e}")
        dtf = check_real("dt_fraction", self.dt_fraction)
        if not MIN_DT_FRACTION <= dtf <= 0.5:
            raise ValueError(f"dt_fraction (time step / t_c) must be in [{MIN_DT_FRACTION:g}, "
                             f"0.5], got {dtf}")
        theta = check_real("theta", self.theta)
        if not 0.0 < theta <= 0.01:
            raise ValueError(f"theta (s_min/d) must be in (0, 0.01], got {theta}")
        s_max = check_real("s_max", self.s_max)
        if not theta < s_max <= 0.5:
            raise ValueError(f"s_max must be in (theta={theta}, 0.5] (units of d), got {s_max}")
        ktkn = check_real("kt_over_kn", self.kt_over_kn)
        if not 0.0 < ktkn <= 1.0:
            raise ValueError(f"kt_over_kn must be in (0, 1], got {ktkn}")
        dref = check_real("hertz_overlap_ref", self.hertz_overlap_ref)
        if not 0.0 < dref <= 0.2:
            raise ValueError(f"hertz_overlap_ref must be in (0, 0.2], got {dref}")

        setf("phi", phi)
        setf("gamma_hat", gamma_hat)
        setf("mu", mu)
        setf("contact", contact)
        setf("cohesion", cohesion)
        setf("bond", bond)
        setf("n_particles", n)
        setf("seed", seed)
        setf("restitution", e)
        setf("dt_fraction", dtf)
        setf("theta", theta)
        setf("s_max", s_max)
        setf("kt_over_kn", ktkn)
        setf("hertz_overlap_ref", dref)

        if self.box_length < 2.0 * (self.r_cut + MIN_SKIN):
            raise ValueError(
                f"n_particles={n} at phi={phi} gives a box of {self.box_length:.3f} d, smaller than "
                f"twice the interaction range {self.r_cut:.3f} d plus skin; use more particles"
                + (" or a smaller s_max" if cohesion == "vdw" else "")
            )

    # ------------------------------------------------------------------ derived quantities
    @property
    def diameter(self) -> float:
        """Particle diameter d (= 1)."""
        return 1.0

    @property
    def density(self) -> float:
        """Solid density rho_s (= 1)."""
        return 1.0

    @property
    def k_n(self) -> float:
        """Normal stiffness k_n (= 1): force/length (Hookean) or stress (Hertz)."""
        return 1.0

    @property
    def k_t(self) -> float:
        """Tangential stiffness k_t = (k_t/k_n) k_n, Eq. (2)."""
        return self.kt_over_kn * self.k_n

    @property
    def mass(self) -> float:
        """Particle mass m = rho_s pi d^3 / 6."""
        return self.density * math.pi * self.diameter**3 / 6.0

    @property
    def m_eff(self) -> float:
        """Effective mass of a pair, m_i m_j / (m_i + m_j) = m / 2."""
        return 0.5 * self.mass

    @property
    def volume(self) -> float:
        """Box volume V = N m / (rho_s phi)."""
        return self.n_particles * self.mass / (self.density * self.phi)

    @property
    def box_length(self) -> float:
        """Edge of the cubic periodic box, V^(1/3) (units of d)."""
        return self.volume ** (1.0 / 3.0)

    @property
    def shear_rate(self) -> float:
        """Shear rate gdot in scaled units (equals gamma_hat since d = rho_s = k_n = 1)."""
        return self.gamma_hat

    @property
    def gamma_n(self) -> float:
        """Normal damping gamma_n (1/time) from e = exp(-gamma_n pi / sqrt(4 k_n/m_eff - gamma_n^2)).

        Sec. II, Hookean definition; Hertz uses the same gamma_n / sqrt(k_n / m_eff).
        """
        log_e = -math.log(self.restitution)
        omega0 = math.sqrt(self.k_n / self.m_eff)
        return 2.0 * omega0 * log_e / math.sqrt(math.pi**2 + log_e**2)

    @property
    def gamma_t(self) -> float:
        """Tangential damping gamma_t (= 0, Sec. II)."""
        return 0.0

    @property
    def t_c(self) -> float:
        """Binary collision time (scaled time units).

        Hookean: ``pi / sqrt(k_n/m_eff - gamma_n^2/4)`` exactly.  Hertz: the same expression with
        the stiffness and damping multiplied by ``f(delta_ref d/4) = sqrt(delta_ref/4)``, i.e. the
        linearised Hertz contact at the reference overlap ``hertz_overlap_ref``.
        """
        w2 = self.k_n / self.m_eff - 0.25 * self.gamma_n**2
        t = math.pi / math.sqrt(w2)
        if self.contact == "hertz":
            t /= (self.hertz_overlap_ref * self.diameter / 4.0) ** 0.25
        return t

    @property
    def dt(self) -> float:
        """Time step ``dt_fraction * t_c``."""
        return self.dt_fraction * self.t_c

    @property
    def s_min(self) -> float:
        """Gap below which the vdW force of Eq. (3) saturates, ``theta d``."""
        return self.theta * self.diameter

    @property
    def hamaker(self) -> float:
        """Hamaker constant A of Eq. (3) from Bo* (0 unless cohesion='vdw').

        Hookean: ``A = 24 Bo* k theta^2 d^2``; Hertz: ``A = 24 Bo* k theta^2 d^3`` (Sec. II).
        """
        if self.cohesion != "vdw":
            return 0.0
        power = 2 if self.contact == "hookean" else 3
        return 24.0 * self.bond * self.k_n * self.theta**2 * self.diameter**power

    @property
    def n_a(self) -> float:
        """Rognon cohesion strength N_A = Bo* k d of Eq. (4) (0 unless cohesion='rognon')."""
        if self.cohesion != "rognon":
            return 0.0
        return self.bond * self.k_n * self.diameter

    @property
    def r_cut(self) -> float:
        """Centre-distance range of the pair interactions: d + s_max with vdW, d otherwise."""
        if self.cohesion == "vdw" and self.bond > 0.0:
            return self.diameter + self.s_max * self.diameter
        return self.diameter

    @property
    def stress_unit(self) -> str:
        """Unit of the scaled stresses: 'k/d' (Hookean) or 'k' (Hertz)."""
        return "k/d" if self.contact == "hookean" else "k"

    @property
    def steps_per_strain(self) -> float:
        """Number of time steps per unit strain, ``1 / (gdot dt)``."""
        return 1.0 / (self.shear_rate * self.dt)

    # ------------------------------------------------------------------ conversions
    def replace(self, **changes: Any) -> "Scene":
        """A copy with some inputs changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The inputs as a plain dict (JSON-serialisable)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Scene":
        """Inverse of :meth:`to_dict`; unknown keys are refused."""
        names = {f.name for f in dataclasses.fields(cls)}
        extra = set(data) - names
        if extra:
            raise ValueError(f"unknown Scene fields {sorted(extra)}; valid: {sorted(names)}")
        return cls(**data)


def check_run_lengths(scene: "Scene", strain: float, average_strain: float) -> tuple[float, float]:
    """Validate the arguments every engine's ``run`` shares; return (strain, average_strain).

    Raises
    ------
    ValueError
        ``scene`` is not a :class:`Scene`, ``strain <= 0``, or ``average_strain`` outside
        ``(0, strain]``.

    Examples
    --------
    >>> from cohesive_rheology.dem import Scene, check_run_lengths
    >>> check_run_lengths(Scene(phi=0.6, gamma_hat=1e-3), 4, 2)
    (4.0, 2.0)
    """
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a cohesive_rheology.dem.Scene, got {type(scene).__name__}")
    strain = check_real("strain", strain)
    average_strain = check_real("average_strain", average_strain)
    if not strain > 0:
        raise ValueError(f"strain must be > 0, got {strain}")
    if not 0 < average_strain <= strain:
        raise ValueError(f"average_strain must be in (0, strain={strain}], got {average_strain}")
    return strain, average_strain


def check_run_cost(scene: "Scene", strain: float, max_steps: float | None = DEFAULT_MAX_STEPS
                   ) -> float:
    """The time steps ``strain / (gamma_dot dt)`` a run of ``scene`` to ``strain`` takes;
    refused beyond ``max_steps`` before any work.

    Parameters
    ----------
    scene : Scene
    strain : float
        The largest strain the run may reach (``max_strain`` of an open-ended run).
    max_steps : float or None
        Limit (default :data:`DEFAULT_MAX_STEPS`); None accepts any cost.

    Raises
    ------
    ValueError
        The run would take more than ``max_steps`` steps; the message gives the estimate and
        how to ask for it explicitly.

    Examples
    --------
    >>> from cohesive_rheology.dem import Scene
    >>> f"{check_run_cost(Scene(phi=0.6, gamma_hat=1e-3), 4.0):.3g}"
    '1.24e+05'
    >>> check_run_cost(Scene(phi=0.6, gamma_hat=1e-8), 4.0)
    Traceback (most recent call last):
    ...
    ValueError: this run would take 1.24e+10 time steps (strain 4 at gamma_hat=1e-08, dt_fraction=0.02), more than max_steps=1e+08; pass max_steps=None (or a larger max_steps) to run it anyway
    """
    steps = float(strain) * scene.steps_per_strain
    if max_steps is not None and steps > max_steps:
        raise ValueError(
            f"this run would take {steps:.3g} time steps (strain {strain:g} at gamma_hat="
            f"{scene.gamma_hat:g}, dt_fraction={scene.dt_fraction:g}), more than max_steps="
            f"{max_steps:.3g}; pass max_steps=None (or a larger max_steps) to run it anyway")
    return steps
