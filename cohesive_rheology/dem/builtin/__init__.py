"""The built-in numba DEM engine (``run(..., engine="builtin")``).

Modules, from the arrays up:

* :mod:`.layout` -- named indices of the parameter vector, the float state and the stress
  accumulator the kernels share with Python, and the kernels' status codes;
* :mod:`.kernels` -- the numba kernels (neighbour lists, contact and vdW forces, the time loop
  of many steps per call, structure measurements, the random packing);
* :mod:`.state` -- :class:`DEMState`, the arrays the kernels advance, and the parameter vector
  of a scene;
* :mod:`.observables` -- stress Eq. (5), coordination numbers and profiles of a state;
* :mod:`.checkpoint` -- checkpoint files (state, contact history, samples) and resume;
* :mod:`.loop` -- preparation, the time loop, sampling and the stop rule (:func:`run_builtin`).
"""

from __future__ import annotations

from .loop import RunInterrupted, advance, prepare, run_builtin, spatial_order
from .state import DEFAULT_SKIN, DEMBlowUpError, DEMState, kernel_params, make_state

__all__ = [
    "DEFAULT_SKIN",
    "DEMBlowUpError",
    "DEMState",
    "RunInterrupted",
    "advance",
    "kernel_params",
    "make_state",
    "prepare",
    "run_builtin",
    "spatial_order",
]
