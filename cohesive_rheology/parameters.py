"""Named parameter sets of the cohesive rheology model.

The values live in one package data file, ``cohesive_rheology/data/parameter_sets.csv``, with a
source ("Table I", "Sec. VI B text", "fitted: data/dem/<file>") and an uncertainty per value. This
module reads that file; the documentation table (``docs/parameters.md``) is generated from it by
:func:`parameter_table_markdown`, so the two cannot drift apart.

Sets (Gu, Chialvo & Sundaresan, Phys. Rev. E 90, 032206 (2014)):

``"hookean-vdw"``
    Hookean contact, van der Waals cohesion, Table I, mu = 0.1, 0.3, 0.5. The transcription of
    Table I lost ``alpha_inert`` and ``alpha_coh2``: they are *missing* until fitted from the
    project's own DEM data (Appendix B procedure, :mod:`cohesive_rheology.calibration`).
``"hertz-vdw"``
    Hertzian contact, van der Waals cohesion, Sec. VI. Complete for mu = 0.1; for mu = 0.3 and
    0.5 the paper gives only ``eps`` (and ``chi``).
``"hookean-rognon"``
    Hookean contact, the cohesion model of Rognon et al. [Eq. (4)], Sec. VI, mu = 0.1;
    inherits ``alpha_inert`` from Table I, so it is missing too.

A closure that needs a missing value raises :class:`MissingParameterError`, which names the value
and says how it is obtained. There are no guessed numbers.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from types import MappingProxyType
from typing import Mapping

__all__ = [
    "ParameterSet",
    "PARAMETER_SETS",
    "MissingParameterError",
    "parameter_set",
    "complete_parameter_sets",
    "parameter_table_markdown",
    "MODEL_CONSTANTS",
]

#: Names of the model constants, in the order of the paper (Table I, then Sec. VI).
MODEL_CONSTANTS: tuple[str, ...] = (
    "phi_c", "chi", "eps", "alpha_qs", "alpha_int", "alpha_inert", "phi_a", "alpha_coh1",
    "alpha_coh2", "eta_s", "I_0", "alpha_1", "beta_1", "gamma_hat_0", "alpha_2", "beta_2",
    "alpha_3", "alpha_4", "alpha_5",
)

_DESCRIPTIONS = {
    "phi_c": "critical (jamming) volume fraction, Eqs. (7)-(12)",
    "chi": "inertial exponent, Eq. (9)",
    "eps": "quasistatic exponent, Eq. (7)",
    "alpha_qs": "quasistatic prefactor, Eq. (7)",
    "alpha_int": "intermediate prefactor, Eq. (8)",
    "alpha_inert": "inertial prefactor, Eq. (9)",
    "phi_a": "volume fraction where p_coh,1 vanishes, Eq. (11)",
    "alpha_coh1": "cohesive prefactor below phi_c, Eq. (11)",
    "alpha_coh2": "cohesive prefactor of the intermediate branch, Eq. (12)",
    "eta_s": "yield stress ratio, Eq. (14)",
    "I_0": "inertial-number scale, Eq. (14)",
    "alpha_1": "hard-particle stress-ratio rise, Eq. (14)",
    "beta_1": "exponent of Eq. (14)",
    "gamma_hat_0": "softness shear-rate scale, Eq. (15)",
    "alpha_2": "softness correction amplitude, Eq. (15)",
    "beta_2": "exponent of Eq. (15)",
    "alpha_3": "lumped (Z - Z_n) eta_s / pi, Eqs. (18), (19), (25)",
    "alpha_4": "cohesive-inertial transition rate / sqrt(Bo*), Eqs. (19), (25), (26)",
    "alpha_5": "Rognon cohesion stress-ratio slope, Eq. (26)",
}

_SET_KINDS = {
    "hookean-vdw": ("hookean", "vdw"),
    "hertz-vdw": ("hertz", "vdw"),
    "hookean-rognon": ("hookean", "rognon"),
}


class MissingParameterError(LookupError):
    """A closure needs a model constant that the parameter set does not have.

    The message names the constant, the set, and how the value is obtained.
    """


@dataclass(frozen=True)
class ParameterSet:
    """Model constants of the blended pressure (Eq. 10) and stress-ratio (Eqs. 13-19, 25, 26) model.

    All constants are dimensionless: pressures are scaled by k/d (Hookean) or k (Hertz), shear
    rates as gamma_hat = gdot d / sqrt(k / (rho_s d)) (Hookean) or gdot d / sqrt(k / rho_s) (Hertz).
    A constant that is ``None`` is either missing (listed in :attr:`missing` with how to obtain
    it) or not part of this model (e.g. ``alpha_5`` outside the Rognon set).

    Build your own set with ``ParameterSet(name="mine", mu=0.2, contact="hookean",
    cohesion="vdw", phi_c=..., ...)`` or ``dataclasses.replace(ps, alpha_inert=0.1)``.

    Examples
    --------
    >>> import dataclasses
    >>> mine = dataclasses.replace(parameter_set("hertz-vdw"), name="mine", alpha_inert=0.1)
    >>> mine.alpha_inert, mine.complete
    (0.1, True)
    """

    name: str
    mu: float
    contact: str = "hookean"
    cohesion: str = "vdw"
    phi_c: float | None = None
    chi: float | None = None
    eps: float | None = None
    alpha_qs: float | None = None
    alpha_int: float | None = None
    alpha_inert: float | None = None
    phi_a: float | None = None
    alpha_coh1: float | None = None
    alpha_coh2: float | None = None
    eta_s: float | None = None
    I_0: float | None = None
    alpha_1: float | None = None
    beta_1: float | None = None
    gamma_hat_0: float | None = None
    alpha_2: float | None = None
    beta_2: float | None = None
    alpha_3: float | None = None
    alpha_4: float | None = None
    alpha_5: float | None = None
    #: one-sigma uncertainty per constant where the source gives one
    uncertainties: Mapping[str, float] = field(default_factory=dict, compare=False, repr=False)
    #: source of each constant ("Table I", "Sec. VI B text", "fitted: ...")
    sources: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)
    #: constants that are missing, with how each is obtained
    missing: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.contact not in ("hookean", "hertz"):
            raise ValueError(f"contact must be 'hookean' or 'hertz', got {self.contact!r}")
        if self.cohesion not in ("vdw", "rognon"):
            raise ValueError(f"cohesion must be 'vdw' or 'rognon', got {self.cohesion!r}")
        for name in MODEL_CONSTANTS:
            v = getattr(self, name)
            if v is not None:
                v = float(v)
                if not math.isfinite(v):
                    raise ValueError(f"parameter {name} must be finite, got {v}")
                object.__setattr__(self, name, v)
        object.__setattr__(self, "mu", float(self.mu))
        for attr in ("uncertainties", "sources", "missing"):
            object.__setattr__(self, attr, MappingProxyType(dict(getattr(self, attr))))

    # -- access -----------------------------------------------------------------------------
    def require(self, *names: str) -> tuple[float, ...]:
        """Return the values of ``names``; raise :class:`MissingParameterError` if any is absent.

        Examples
        --------
        >>> ps = parameter_set("hertz-vdw", mu=0.1)
        >>> ps.require("phi_c", "chi")
        (0.614, 1.43)
        """
        out = []
        absent = [n for n in names if getattr(self, n) is None]
        if absent:
            lines = []
            for n in absent:
                how = self.missing.get(n)
                if how is None:
                    how = "it is not part of this model (contact=%r, cohesion=%r)" % (
                        self.contact, self.cohesion)
                lines.append(f"  {n} ({_DESCRIPTIONS.get(n, '')}): {how}")
            raise MissingParameterError(
                f"parameter set {self.name!r} (mu={self.mu:g}) has no value for "
                f"{', '.join(absent)}:\n" + "\n".join(lines) +
                "\nFit it from DEM data with cohesive_rheology.calibration "
                "(`cohesive-rheology calibrate`), or pass a ParameterSet with the value set "
                "(dataclasses.replace(params, name=value)).")
        for n in names:
            out.append(getattr(self, n))
        return tuple(out)

    def published(self) -> "ParameterSet":
        """The set with the paper's values only: constants fitted by this project are dropped.

        A constant whose source starts with ``"fitted:"`` (e.g. ``alpha_inert`` of Table I, which
        the transcription lost) becomes missing again, with a note saying where the fitted value
        is. Use it to compare a calibration against the paper.

        Examples
        --------
        >>> ps = parameter_set("hookean-vdw", mu=0.1)
        >>> ps.complete, ps.published().missing_names
        (True, ('alpha_inert', 'alpha_coh2'))
        """
        changes: dict[str, object] = {}
        missing = dict(self.missing)
        sources = dict(self.sources)
        unc = dict(self.uncertainties)
        for n in MODEL_CONSTANTS:
            src = self.sources.get(n, "")
            if getattr(self, n) is not None and src.startswith("fitted:"):
                changes[n] = None
                missing[n] = f"not legible/given in the paper; this project's value: {src}"
                sources[n] = "paper: missing"
                unc.pop(n, None)
        if not changes:
            return self
        return dataclasses.replace(self, missing=missing, sources=sources, uncertainties=unc,
                                   **changes)

    @property
    def complete(self) -> bool:
        """True when every constant the model of this set uses is present.

        Examples
        --------
        >>> parameter_set("hertz-vdw", mu=0.1).complete, parameter_set("hertz-vdw", mu=0.3).complete
        (True, False)
        """
        return not self.missing_names

    @property
    def missing_names(self) -> tuple[str, ...]:
        """Names of the constants this model needs but the set lacks.

        Examples
        --------
        >>> parameter_set("hertz-vdw", mu=0.3).missing_names[:3]
        ('phi_c', 'alpha_qs', 'alpha_int')
        """
        return tuple(n for n in self.needed_names if getattr(self, n) is None)

    @property
    def needed_names(self) -> tuple[str, ...]:
        """Constants used by the pressure and stress-ratio closures of this set's model.

        Examples
        --------
        >>> parameter_set("hookean-rognon", mu=0.1).needed_names[-1]       # Eq. (26)
        'alpha_5'
        """
        names = [n for n in MODEL_CONSTANTS if n not in ("alpha_3", "alpha_5")]
        names.append("alpha_5" if self.cohesion == "rognon" else "alpha_3")
        return tuple(names)

    @property
    def pressure_scale(self) -> str:
        """How pressure is made dimensionless: ``"k/d"`` (Hookean) or ``"k"`` (Hertz).

        Examples
        --------
        >>> parameter_set("hookean-vdw").pressure_scale, parameter_set("hertz-vdw").pressure_scale
        ('k/d', 'k')
        """
        return "k/d" if self.contact == "hookean" else "k"

    def to_dict(self) -> dict[str, float | None]:
        """The constants as a plain dict (None for absent ones).

        Examples
        --------
        >>> d = parameter_set("hertz-vdw", mu=0.1).to_dict()
        >>> d["phi_c"], d["alpha_5"]
        (0.614, None)
        """
        return {n: getattr(self, n) for n in MODEL_CONSTANTS}


def _data_rows() -> list[dict[str, str]]:
    with resources.files("cohesive_rheology").joinpath("data/parameter_sets.csv").open(
            "r", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _load_sets() -> dict[str, dict[float, ParameterSet]]:
    grouped: dict[tuple[str, float], list[dict[str, str]]] = {}
    for row in _data_rows():
        key = (row["set"], float(row["mu"]))
        grouped.setdefault(key, []).append(row)
    sets: dict[str, dict[float, ParameterSet]] = {}
    for (name, mu), rows in grouped.items():
        contact, cohesion = _SET_KINDS[name]
        values: dict[str, float | None] = {}
        unc: dict[str, float] = {}
        src: dict[str, str] = {}
        missing: dict[str, str] = {}
        for r in rows:
            n = r["name"]
            if n not in MODEL_CONSTANTS:
                raise ValueError(f"parameter_sets.csv: unknown constant {n!r} in set {name}")
            src[n] = r["source"]
            if r["value"].strip():
                values[n] = float(r["value"])
                if r["uncertainty"].strip():
                    unc[n] = float(r["uncertainty"])
            else:
                values[n] = None
                missing[n] = r["note"] or "not given in the source"
        sets.setdefault(name, {})[mu] = ParameterSet(
            name=name, mu=mu, contact=contact, cohesion=cohesion, uncertainties=unc,
            sources=src, missing=missing, **values)
    return {k: dict(sorted(v.items())) for k, v in sets.items()}


#: All named parameter sets: ``PARAMETER_SETS[name][mu] -> ParameterSet``.
PARAMETER_SETS: Mapping[str, Mapping[float, ParameterSet]] = MappingProxyType(
    {k: MappingProxyType(v) for k, v in _load_sets().items()})


def parameter_set(name: str, mu: float = 0.1) -> ParameterSet:
    """Return a named parameter set of the paper.

    Parameters
    ----------
    name : {"hookean-vdw", "hertz-vdw", "hookean-rognon"}
        Contact and cohesion model: Table I (Hookean + van der Waals) or Sec. VI.
    mu : float, default 0.1
        Interparticle friction coefficient. Table I has 0.1, 0.3 and 0.5.

    Returns
    -------
    ParameterSet
        Frozen. ``ps.complete`` tells whether every constant is known; a closure that needs a
        missing one raises :class:`MissingParameterError` naming it.

    Raises
    ------
    ValueError
        For an unknown name or friction coefficient; the message lists what exists.

    Examples
    --------
    >>> ps = parameter_set("hertz-vdw", mu=0.1)
    >>> ps.phi_c, ps.complete
    (0.614, True)
    """
    if name not in PARAMETER_SETS:
        raise ValueError(
            f"unknown parameter set {name!r}; available sets: "
            + ", ".join(f"{k} (mu = {', '.join(f'{m:g}' for m in v)})"
                        for k, v in PARAMETER_SETS.items()))
    by_mu = PARAMETER_SETS[name]
    for m, ps in by_mu.items():
        if abs(m - float(mu)) < 1e-9:
            return ps
    raise ValueError(
        f"parameter set {name!r} has no friction coefficient mu = {mu!r}; available: "
        + ", ".join(f"{m:g}" for m in by_mu))


def complete_parameter_sets() -> list[ParameterSet]:
    """The named parameter sets that have every constant their model uses.

    Returns
    -------
    list of ParameterSet
        In the order of :data:`PARAMETER_SETS` (by name, then by friction coefficient).

    Examples
    --------
    >>> [(ps.name, ps.mu) for ps in complete_parameter_sets()][:1]
    [('hookean-vdw', 0.1)]
    """
    return [ps for by_mu in PARAMETER_SETS.values() for ps in by_mu.values() if ps.complete]


def parameter_table_markdown() -> str:
    """The parameter table of the docs, generated from the package data file.

    Returns
    -------
    str
        Markdown: one table per set, a row per constant with value, uncertainty, source, note.

    Examples
    --------
    >>> md = parameter_table_markdown()
    >>> md.splitlines()[0]
    '# Model parameters and their provenance'
    >>> "## hertz-vdw, mu = 0.1 (complete)" in md
    True
    """
    rows = _data_rows()
    out = ["# Model parameters and their provenance", "",
           "Generated from `cohesive_rheology/data/parameter_sets.csv` by "
           "`cohesive-rheology params --markdown > docs/parameters.md`; do not edit by hand.", "",
           "Pressures are scaled by k/d (Hookean) or k (Hertz); shear rates by "
           "sqrt(k/(rho_s d))/d (Hookean) or sqrt(k/rho_s)/d (Hertz). "
           "'missing' means the closure raises MissingParameterError until the value is fitted.",
           ""]
    grouped: dict[tuple[str, str], list[dict[str, str]]] = {}
    for r in rows:
        grouped.setdefault((r["set"], r["mu"]), []).append(r)
    for (name, mu), rs in grouped.items():
        ps = parameter_set(name, float(mu))
        status = "complete" if ps.complete else "incomplete: missing " + ", ".join(
            ps.missing_names)
        out += [f"## {name}, mu = {mu} ({status})", "",
                "| constant | meaning | value | uncertainty | source | note |",
                "|---|---|---|---|---|---|"]
        for r in rs:
            val = r["value"] or "**missing**"
            out.append(f"| `{r['name']}` | {_DESCRIPTIONS[r['name']]} | {val} | "
                       f"{r['uncertainty'] or '-'} | {r['source']} | {r['note']} |")
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":  # pragma: no cover
    print(parameter_table_markdown())
