"""export-c / export-fortran, the C and Fortran worked examples, and the docstring examples of
the compiled-closure modules.

The exported initializers are compiled (gcc -std=c99 and g++ with -Wall -Wextra -Werror, and
gfortran) and read back: every value must be the set's, bit for bit (the layout of
jit.pack). The worked examples of docs/examples/ are compiled and run; their cells must satisfy
the model: numpy's shear stress at the printed rate equals the cell's stress, and p, eta are
numpy's.
"""

from __future__ import annotations

import doctest
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cohesive_rheology as cr
from cohesive_rheology import export, jit, kernel_layout
from cohesive_rheology.cli import main

INC = Path(cr.get_include())
EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"
SETS = [(name, mu) for name, by_mu in cr.PARAMETER_SETS.items() for mu, ps in by_mu.items()
        if ps.complete]
needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
needs_gfortran = pytest.mark.skipif(shutil.which("gfortran") is None,
                                    reason="gfortran not installed")


def _sh(cmd, cwd):
    res = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    assert res.returncode == 0, f"{' '.join(map(str, cmd))}:\n{res.stdout}\n{res.stderr}"
    return res.stdout


def _cli(capsys, *argv):
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_export_c_prints_initializer_with_provenance(capsys):
    rc, out, _ = _cli(capsys, "export-c", "--set", "hookean-vdw", "--mu", "0.1")
    assert rc == 0
    assert "static const cr_params cr_hookean_vdw_mu0p1 = {" in out
    assert "alpha_inert: fitted: data/dem/" in out          # provenance of a fitted value
    assert "phi_c: Table I; +- 0.001" in out
    assert "cohesive-rheology export-c --set hookean-vdw --mu 0.1" in out


def test_export_refuses_incomplete_set_naming_values(capsys):
    rc, _, err = _cli(capsys, "export-c", "--set", "hertz-vdw", "--mu", "0.3")
    assert rc == 2 and "phi_c" in err and "alpha_qs" in err
    rc, _, err = _cli(capsys, "export-fortran", "--set", "hookean-vdw", "--mu", "0.1",
                      "--published")
    assert rc == 2 and "alpha_inert" in err


def test_export_calibrated_set(capsys):
    fit = Path(__file__).resolve().parents[1] / "data" / "fits" / "hookean-vdw-mu0.1-N2000.json"
    if not fit.exists():
        pytest.skip(f"{fit} not present")
    from cohesive_rheology.calibration import fitted_parameter_set

    ps = fitted_parameter_set(fit, base=cr.parameter_set("hookean-vdw", 0.1))
    rc, out, _ = _cli(capsys, "export-c", "--set", "hookean-vdw", "--mu", "0.1", "--fit",
                      str(fit))
    assert rc == 0
    assert f"    {ps.phi_c!r},  /* phi_c: fitted: " in out
    assert f"--fit {fit}" in out


C_READBACK = r"""
#include <stdio.h>
#include "params.h"
int main(void)
{
    const double *v = (const double *)&%(name)s;
    unsigned i;
    for (i = 0; i < sizeof(cr_params) / sizeof(double); ++i) printf("%%.17g\n", v[i]);
    return 0;
}
"""

F_READBACK = """
program readback
  use cohesive_rheology
  implicit none
  include "params.inc"
  write (*, '(es25.17e3)') %(name)s
end program readback
"""


@needs_gcc
@pytest.mark.parametrize("name,mu", SETS)
@pytest.mark.parametrize("compiler", ["gcc", "g++"])
def test_exported_c_compiles_and_round_trips(tmp_path, name, mu, compiler):
    ps = cr.parameter_set(name, mu)
    (tmp_path / "params.h").write_text(export.c_initializer(ps))
    src = "readback.c" if compiler == "gcc" else "readback.cpp"
    (tmp_path / src).write_text(C_READBACK % {"name": export.identifier(ps)})
    std = ["-std=c99", "-pedantic"] if compiler == "gcc" else ["-pedantic"]
    _sh([compiler, *std, "-Wall", "-Wextra", "-Werror", f"-I{INC}", src, "-o", "rb", "-lm"],
        tmp_path)
    got = np.array([float(x) for x in _sh(["./rb"], tmp_path).split()])
    np.testing.assert_array_equal(got, jit.pack(ps))


@needs_gfortran
@pytest.mark.parametrize("name,mu", SETS)
def test_exported_fortran_compiles_and_round_trips(tmp_path, name, mu):
    ps = cr.parameter_set(name, mu)
    (tmp_path / "params.inc").write_text(export.fortran_parameter(ps))
    (tmp_path / "rb.f90").write_text(F_READBACK % {"name": export.identifier(ps)})
    fl = ["-std=f2003", "-Wall", "-Werror"]
    _sh(["gfortran", *fl, "-c", str(INC / "cohesive_rheology.f90")], tmp_path)
    _sh(["gfortran", *fl, "rb.f90", "-o", "rb"], tmp_path)
    got = np.array([float(x) for x in _sh(["./rb"], tmp_path).split()])
    np.testing.assert_array_equal(got, jit.pack(ps))


def _check_example_output(text):
    ps = cr.parameter_set("hookean-vdw", 0.1)
    rows = np.array([[float(x) for x in line.split()] for line in text.splitlines()
                     if line.strip() and not line.startswith("#")])
    assert rows.shape == (6, 5)
    phi, tau, g, p, eta = rows.T
    bond = 2e-5
    assert np.all(g > 1e-6)   # every cell flows
    np.testing.assert_allclose(cr.shear_stress(phi, g, bond, ps), tau, rtol=1e-10)
    np.testing.assert_allclose(p, cr.pressure(phi, g, bond, ps), rtol=1e-12)
    np.testing.assert_allclose(eta, cr.stress_ratio(phi, g, bond, ps), rtol=1e-12)


@needs_gcc
def test_c_example_runs(tmp_path, capsys):
    rc, out, _ = _cli(capsys, "export-c", "--set", "hookean-vdw", "--mu", "0.1")
    (tmp_path / "params.h").write_text(out)
    src = EXAMPLES / "cfd_example.c"
    assert len(src.read_text().splitlines()) <= 45
    _sh(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", f"-I{INC}", "-I.", str(src),
         "-o", "ex", "-lm"], tmp_path)
    _check_example_output(_sh(["./ex"], tmp_path))


@needs_gcc
@needs_gfortran
def test_fortran_example_runs(tmp_path, capsys):
    rc, out, _ = _cli(capsys, "export-fortran", "--set", "hookean-vdw", "--mu", "0.1")
    (tmp_path / "params.inc").write_text(out)
    _sh(["gcc", "-O2", "-c", f"-I{INC}", str(INC / "cohesive_rheology_ext.c")], tmp_path)
    _sh(["gfortran", "-O2", "-c", str(INC / "cohesive_rheology.f90")], tmp_path)
    _sh(["gfortran", "-std=f2003", "-Wall", "-Werror", "-O2", "-I.",
         str(EXAMPLES / "cfd_example.f90"), "cohesive_rheology.o", "cohesive_rheology_ext.o",
         "-o", "ex", "-lm"], tmp_path)
    _check_example_output(_sh(["./ex"], tmp_path))


@pytest.mark.parametrize("mod", [jit, export, kernel_layout], ids=lambda m: m.__name__)
def test_docstring_examples(mod):
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert res.attempted > 0 and res.failed == 0


def test_import_does_not_need_numba():
    code = ("import sys, cohesive_rheology as cr; from cohesive_rheology import export; "
            "export.c_initializer(cr.parameter_set('hertz-vdw', 0.1)); "
            "assert 'numba' not in sys.modules, 'numba imported'")
    subprocess.run([sys.executable, "-c", code], check=True)
