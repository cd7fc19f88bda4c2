"""The kernel tests once more in pure Python (``NUMBA_DISABLE_JIT=1``), as pvlib does for its
numba paths: the compiled and interpreted kernels must agree on the same physics.

The 1e5-step energy test is left out here (hours without the JIT); it runs compiled in
``test_dem_kernels.py``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


def test_kernel_suite_without_jit():
    here = Path(__file__).parent
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "not slow",
         str(here / "test_dem_kernels.py"), "-k", "not energy"],
        env=env, capture_output=True, text=True, timeout=900,
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "passed" in out.stdout and "failed" not in out.stdout
