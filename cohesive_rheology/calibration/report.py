r"""Output of a calibration: parameter rows, the package parameter CSV, comparison tables.

The fitted constants reach the package through
``cohesive_rheology/data/parameter_sets.csv``: :func:`parameter_rows` turns a fit into rows of
that file (value, uncertainty, source ``"fitted: data/dem/<files>, <step>"``, note),
:func:`write_parameter_rows` writes them as a CSV of their own, and
:func:`update_parameter_sets` replaces the matching rows of the package file.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

from ..parameters import MODEL_CONSTANTS, ParameterSet, parameter_set
from .procedure import CalibrationResult, _as_result

__all__ = ["PARAMETER_FILE", "PARAMETER_COLUMNS", "format_value_error", "parameter_rows",
           "write_parameter_rows", "update_parameter_sets", "comparison_table_markdown",
           "comparison_table_multi"]

#: The package's parameter table, which :func:`cohesive_rheology.parameter_set` reads.
PARAMETER_FILE = Path(__file__).resolve().parents[1] / "data" / "parameter_sets.csv"

#: Columns of the parameter table.
PARAMETER_COLUMNS = ("set", "mu", "name", "value", "uncertainty", "source", "note")


def format_value_error(v: float, e: float | None) -> tuple[str, str]:
    """Value and standard error as strings, rounded to the second significant digit of the
    error (no or a non-positive error: the value to 4 significant digits and "").

    Examples
    --------
    >>> from cohesive_rheology.calibration import format_value_error
    >>> format_value_error(0.61423, 0.00123)
    ('0.6142', '0.0012')
    >>> format_value_error(2.0812, None)
    ('2.081', '')
    """
    if e is None or not np.isfinite(e) or e <= 0:
        return f"{v:.4g}", ""
    digits = max(0, -int(math.floor(math.log10(e))) + 1)
    return f"{v:.{digits}f}", f"{e:.{digits}f}"


def parameter_rows(fit_file_or_result: CalibrationResult | str | Path,
                   base: ParameterSet | None = None, *, names: Iterable[str] | None = None
                   ) -> list[dict[str, str]]:
    """Rows for ``cohesive_rheology/data/parameter_sets.csv`` from a fit.

    One row per fitted constant (or per ``names``), columns set, mu, name, value, uncertainty,
    source ("fitted: data/dem/<file>, <step>"), note.

    Examples
    --------
    >>> import dataclasses, numpy as np, pandas as pd, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import calibrate, parameter_rows
    >>> base = cr.parameter_set("hookean-vdw", 0.1).published()
    >>> phi, g = np.meshgrid([0.50, 0.53, 0.56, 0.58], [1e-3, 3e-3, 1e-2])
    >>> df = pd.DataFrame({"phi": phi.ravel(), "gamma_hat": g.ravel(), "bond": 0.0, "mu": 0.1})
    >>> true = dataclasses.replace(base, alpha_inert=0.05)
    >>> p = cr.pressure(df["phi"], df["gamma_hat"], 0.0, true)
    >>> noise = np.random.default_rng(1).standard_normal(len(df))
    >>> df["pressure"], df["pressure_err"] = p * (1 + 0.01 * noise), 0.01 * p
    >>> fit = calibrate(df, base, steps=("inertial",), fixed=("phi_c", "chi"), seed_error=None,
    ...                 dataset="synthetic")
    >>> [(r["name"], r["value"], r["uncertainty"]) for r in parameter_rows(fit)]
    [('alpha_inert', '0.05012', '0.00011')]
    """
    fit = _as_result(fit_file_or_result)
    if base is None:
        base = parameter_set(fit.base_name, fit.base_mu)
    fitted = fit.fitted
    rows = []
    for n in (names or [m for m in MODEL_CONSTANTS if m in fitted]):
        if n not in fitted:
            continue
        v, e, s = fitted[n]
        val, unc = format_value_error(v, e)
        st = fit.steps[s]
        note = (f"{st.n_points} DEM points; reduced chi^2 {st.redchi:.2g}; selection: "
                f"{st.selection}")
        rows.append({"set": base.name, "mu": f"{base.mu:g}", "name": n, "value": val,
                     "uncertainty": unc, "source": fit.source(s),
                     "note": note})
    return rows


def write_parameter_rows(rows: Sequence[Mapping[str, str]], path: str | Path) -> Path:
    """Write :func:`parameter_rows` as CSV with the header of the package data file.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from cohesive_rheology.calibration import write_parameter_rows
    >>> row = {"set": "mine", "mu": "0.1", "name": "alpha_inert", "value": "0.050",
    ...        "uncertainty": "0.002", "source": "fitted: test", "note": ""}
    >>> out = write_parameter_rows([row], pathlib.Path(tempfile.mkdtemp()) / "rows.csv")
    >>> out.read_text().splitlines()[0]
    'set,mu,name,value,uncertainty,source,note'
    """
    import csv

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(PARAMETER_COLUMNS))
        w.writeheader()
        for r in rows:
            w.writerow(r)
    return path


def comparison_table_multi(fits: Mapping[str, CalibrationResult | str | Path],
                           reference: ParameterSet) -> str:
    """Markdown table of several fits (e.g. two system sizes) against the reference (Table I).

    For each fit a column "value ± error" and a column "difference / combined error".

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import CalibrationResult, StepFit
    >>> from cohesive_rheology.calibration import comparison_table_multi
    >>> st = StepFit("inertial", "step 1", {"phi_c": 0.616}, {"phi_c": 0.001}, ("phi_c",), {},
    ...              12, [], "", 10.0, 1.0, True, "")
    >>> fit = CalibrationResult("synthetic", "hookean-vdw", 0.1, {"inertial": st}, {}, {}, 12,
    ...                         "", "")
    >>> print(comparison_table_multi({"N = 500": fit}, cr.parameter_set("hookean-vdw", 0.1))
    ...       .splitlines()[2])
    | `phi_c` | 0.6160 ± 0.0010 | +1.4 | 0.614 ± 0.001 |
    """
    res = {k: _as_result(v) for k, v in fits.items()}
    head = "| constant | " + " | ".join(f"{k} | {k}: diff / err" for k in res) + " | Table I |"
    lines = [head, "|" + "---|" * (2 + 2 * len(res))]
    names = [n for n in MODEL_CONSTANTS if any(n in r.fitted for r in res.values())]
    for n in names:
        rv = getattr(reference, n)
        re_ = reference.uncertainties.get(n)
        cells = []
        for r in res.values():
            if n not in r.fitted:
                cells += ["-", "-"]
                continue
            v, e, _ = r.fitted[n]
            val, unc = format_value_error(v, e)
            cells.append(f"{val} ± {unc}" if unc else val)
            if rv is None:
                cells.append("-")
            else:
                comb = math.sqrt((e or 0.0) ** 2 + (re_ or 0.0) ** 2)
                cells.append(f"{(v - rv) / comb:+.1f}" + ("" if re_ else "*") if comb > 0
                             else "-")
        ref_s = ("missing (illegible)" if rv is None else
                 (f"{rv:g} ± {re_:g}" if re_ else f"{rv:g}"))
        lines.append(f"| `{n}` | " + " | ".join(cells) + f" | {ref_s} |")
    lines.append("")
    lines.append("\\* Table I prints no uncertainty for this constant: difference in units of "
                 "our standard error alone.")
    return "\n".join(lines)


def comparison_table_markdown(fit_file_or_result: CalibrationResult | str | Path,
                              reference: ParameterSet | None = None) -> str:
    """Markdown table: our fitted constants against the reference (Table I).

    Columns: constant, ours (value ± standard error), Table I (value ± uncertainty where printed),
    difference, and the difference in units of the combined error sqrt(e_ours^2 + e_ref^2)
    (ours alone where Table I prints no uncertainty; '-' where the reference lacks the value).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import CalibrationResult, StepFit
    >>> from cohesive_rheology.calibration import comparison_table_markdown
    >>> st = StepFit("inertial", "step 1", {"phi_c": 0.616}, {"phi_c": 0.001}, ("phi_c",), {},
    ...              12, [], "", 10.0, 1.0, True, "")
    >>> fit = CalibrationResult("synthetic", "hookean-vdw", 0.1, {"inertial": st}, {}, {}, 12,
    ...                         "", "")
    >>> print(comparison_table_markdown(fit).splitlines()[2])
    | `phi_c` | 0.6160 ± 0.0010 | 0.614 ± 0.001 | +0.002 | +1.4 | inertial (12) |
    """
    fit = _as_result(fit_file_or_result)
    if reference is None:
        reference = parameter_set(fit.base_name, fit.base_mu).published()
    lines = ["| constant | ours | Table I | ours - Table I | difference / combined error | "
             "step (points) |", "|---|---|---|---|---|---|"]
    for n in MODEL_CONSTANTS:
        if n not in fit.fitted:
            continue
        v, e, s = fit.fitted[n]
        val, unc = format_value_error(v, e)
        ours = f"{val} ± {unc}" if unc else val
        rv = getattr(reference, n)
        re_ = reference.uncertainties.get(n)
        if rv is None:
            ref_s, diff, nsig = "missing (illegible)", "-", "-"
        else:
            ref_s = f"{rv:g} ± {re_:g}" if re_ else f"{rv:g} (no error printed)"
            d = v - rv
            comb = math.sqrt((e or 0.0) ** 2 + (re_ or 0.0) ** 2)
            diff = f"{d:+.3g}"
            nsig = f"{d / comb:+.1f}" + ("" if re_ else " (ours only)") if comb > 0 else "-"
        st = fit.steps[s]
        lines.append(f"| `{n}` | {ours} | {ref_s} | {diff} | {nsig} | {s} ({st.n_points}) |")
    return "\n".join(lines)


def update_parameter_sets(rows: Sequence[Mapping[str, str]],
                          path: str | Path | None = None) -> Path:
    """Replace the (set, mu, name) rows of the parameter table by ``rows``.

    The Rognon set keeps the Hookean Table I value of alpha_inert (Sec. VI B: the inertial
    regime is noncohesive), so a ``hookean-vdw`` alpha_inert row at mu = 0.1 also replaces the
    ``hookean-rognon`` one, with a note that says so.

    Parameters
    ----------
    rows : sequence of mapping
        :func:`parameter_rows` rows (columns :data:`PARAMETER_COLUMNS`).
    path : path, optional
        The table (default :data:`PARAMETER_FILE`, the package's own).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        A row whose (set, mu, name) the table does not hold: rows are replaced, never added.

    Examples
    --------
    >>> import shutil, tempfile, pathlib
    >>> from cohesive_rheology.calibration import PARAMETER_FILE, update_parameter_sets
    >>> from cohesive_rheology.parameters import parameter_set
    >>> tmp = pathlib.Path(tempfile.mkdtemp()) / "parameter_sets.csv"
    >>> _ = shutil.copy(PARAMETER_FILE, tmp)
    >>> row = {"set": "hookean-vdw", "mu": "0.1", "name": "alpha_inert", "value": "0.0123",
    ...        "uncertainty": "0.0004", "source": "fitted: test", "note": "test row"}
    >>> _ = update_parameter_sets([row], tmp)
    >>> [line.split(",")[0] for line in tmp.read_text().splitlines()
    ...  if ",0.1,alpha_inert,0.0123," in line]
    ['hookean-vdw', 'hookean-rognon']
    """
    import csv

    path = Path(path) if path is not None else PARAMETER_FILE
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        fields = reader.fieldnames
        data = list(reader)
    new = {(r["set"], f"{float(r['mu']):g}", r["name"]): r for r in rows}
    for r in rows:
        if r["set"] == "hookean-vdw" and float(r["mu"]) == 0.1 and r["name"] == "alpha_inert":
            note = r["note"].replace("; Table I value illegible", "")
            new[("hookean-rognon", "0.1", "alpha_inert")] = dict(
                r, set="hookean-rognon",
                note="Sec. VI B keeps the Hookean Table I value (illegible); the inertial regime "
                     "is noncohesive, so the Hookean + vdW fit applies: " + note)
    hit = set()
    for i, d in enumerate(data):
        k = (d["set"], f"{float(d['mu']):g}", d["name"])
        if k in new:
            data[i] = {f: new[k].get(f, "") for f in fields}
            hit.add(k)
    if set(new) - hit:
        raise ValueError(f"{path.name} has no rows for {sorted(set(new) - hit)}; "
                         "update_parameter_sets replaces rows and adds none")
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, lineterminator="\n")
        w.writeheader()
        w.writerows(data)
    return path
