r"""Calibration of the model constants from DEM data: the Appendix B procedure with lmfit.

Gu, Chialvo & Sundaresan (2014) fit the constants of the pressure model (Eqs. 7-12) regime by
regime with the Levenberg-Marquardt method (Appendix B), then the stress-ratio constants
(Eqs. 13-19).  This package does the same with :mod:`lmfit` models that wrap the per-equation
closure functions of :mod:`cohesive_rheology.closures` directly.

The package, module by module (the data flow DEM -> ``data/dem`` -> fit -> parameter CSV):

* :mod:`~cohesive_rheology.calibration.dataset` -- :func:`load_dataset` (sweep CSVs),
  :func:`good_points` (the usable rows), :func:`regime_shares` (the selection rule),
  :func:`log_pressure_sigma` (the weights);
* :mod:`~cohesive_rheology.calibration.errors` -- :func:`replica_errors`: seed replicas pooled
  (:func:`pool_seed_replicas`), the measured seed-to-seed part added to single runs
  (:func:`seed_scatter`, the table :data:`SEED_SCATTER_FILE` written by
  :func:`write_seed_scatter`);
* :mod:`~cohesive_rheology.calibration.models` -- the lmfit models (parameter hints, ``guess``);
* :mod:`~cohesive_rheology.calibration.steps` -- one function per step and :data:`STEP_TABLE`;
* :mod:`~cohesive_rheology.calibration.procedure` -- :func:`calibrate`,
  :class:`CalibrationResult`, :func:`fitted_parameter_set`;
* :mod:`~cohesive_rheology.calibration.report` -- :func:`parameter_rows`,
  :func:`update_parameter_sets` (the package CSV), comparison tables.

The procedure (:func:`calibrate`), step by step
-----------------------------------------------
1. ``inertial`` -- Eq. (9): phi_c, chi (and alpha_inert) from noncohesive points below phi_c
   in the inertial regime.  Fitted as log p (the data span decades).
2. ``quasistatic`` -- Eq. (7): eps and alpha_QS from noncohesive points above phi_c in the
   quasistatic regime, with phi_c fixed from step 1.  A fit with phi_c free is reported as the
   consistency check Appendix B describes ("found to be close").
3. ``cohesive`` -- Eq. (11): phi_a and alpha_coh,1 from cohesive points below phi_c in the
   cohesive regime, phi_c fixed (free-phi_c check reported).
4. ``critical`` -- Eqs. (8) and (12) at phi = phi_c (Fig. 10): alpha_int and alpha_coh,2, fitted
   with the blended pressure of Eq. (10) (which at phi_c is p_int + p_coh,2; the blend absorbs a
   small offset between the simulated phi and the fitted phi_c).
5. ``stress`` -- Eqs. (13)-(15): eta_s, alpha_1, I_0, alpha_2 (others fixed unless asked) from
   noncohesive stress ratios against the measured I and gamma_hat (Fig. 12).
6. ``stress_cohesive`` -- Eq. (19): alpha_3 and alpha_4 from cohesive stress ratios, eta* from
   step 5 and the measured p and I.

Which points belong to which regime (the selection rule)
---------------------------------------------------------
Points are first filtered by :func:`good_points`: sweep status ``ok``, homogeneous shear
(Appendix A), finite positive pressure with a finite error.  A failed or inhomogeneous run never
enters a fit.

Then each point is given the *share* of each regime term in the blended pressure of Eq. (10)
under the current reference parameters (:func:`regime_shares`, the elasticity d ln p / d ln t
of the blend with respect to each term t).  The shares are in [0, 1] and sum to 1;
:func:`cohesive_rheology.closures.regime` is their arg-max.  A point enters the fit of a term
when its share is at least ``min_share`` (default 0.8), so the neglected terms bias the fitted
pressure by at most 1 - min_share.  Note what this implies for Eq. (11): a cohesive point is
dominated by p_coh,1 only where p_coh,1 << p_int + p_coh,2, and since p_coh,1 ~ Bo* while
p_coh,2 ~ Bo*^(eps/(eps+chi)) ~ Bo*^0.33, large Bo* (1e-2) pushes the cohesive points into the
p_coh,2 branch; phi_a and alpha_coh,1 need moderate Bo* and low phi.

The reference starts from ``base`` (e.g. Table I).  A constant the base lacks (alpha_inert,
alpha_coh,2 of the transcribed Table I) is not guessed: for step 1 the first selection is the
paper's threshold rule (noncohesive, phi <= phi_c - 0.005, gamma_hat <= ``inertial_max_rate``),
the fit is repeated with the shares of the fitted values until the selection no longer changes;
a missing alpha_coh,2 counts as 0 in the selections of steps 2-3 (:func:`reference_set`;
conservative: it only lowers the cohesive share).  Step 4 selects points within ``phi_c_tol``
of the fitted phi_c, and for alpha_coh,2 cohesive points with gamma_hat <= alpha_4 sqrt(Bo*)
(the rate-independent plateau of Fig. 10).  With ``n_passes=2`` the whole procedure is repeated
once with the shares of the fitted set.

Pure terms or the blend
-----------------------
Appendix B fits each pure term (Eq. 9, 7, 11) to the points of its regime.  A point with share
0.8 still carries 20 % of other terms, which biases the pure-term fit.  By default
(``blend=True``) steps 1-3 therefore fit the blended Eq. (10) to the same selected points with
only the step's constants free and the others held at the current values; with ``n_passes=2``
(default) the held values are the fitted ones of the first pass.  ``blend=False`` is the
literal Appendix B fit.  How large the bias is on synthetic data is in ``docs/calibration.md``.

Errors and uncertainties
------------------------
Weights are 1/sigma with sigma the DEM standard error (in log fits the relative error,
:func:`log_pressure_sigma`), floored at ``rel_floor`` (default 2 %) so that no single long run
dominates.  lmfit scales the covariance by the reduced chi-square (``scale_covar=True``), so
the reported standard errors reflect the actual scatter of the data about the model.  A step
with too few points or too few distinct phi, a fit that does not converge, no covariance, or a
standard error larger than the value ends in a :class:`CalibrationError` that names the
constants and the DEM data that would constrain them.  Seed replicas and the seed-to-seed part
of the errors: :mod:`cohesive_rheology.calibration.errors`.

Examples
--------
>>> import cohesive_rheology as cr
>>> from cohesive_rheology.calibration import calibrate, load_dataset
>>> df = load_dataset(["data/dem/campaign-hookean-mu0.1.csv"])          # doctest: +SKIP
>>> fit = calibrate(df, cr.parameter_set("hookean-vdw", 0.1).published(),
...                 dataset="data/dem/campaign-hookean-mu0.1.csv")      # doctest: +SKIP
>>> fit.save("data/fits/mine.json"); ps = fit.parameter_set()           # doctest: +SKIP

Running examples on synthetic data are in the docstrings of :func:`calibrate` and of each step.
"""

from __future__ import annotations

from .dataset import (good_points, load_dataset, log_pressure_sigma, reference_set,
                      regime_shares, with_error_estimators)
from .errors import (ERROR_ESTIMATORS, SEED_REGIMES, SEED_SCATTER_FILE, load_seed_scatter,
                     pool_seed_replicas, rel_sd_error, replica_errors, row_as_replica,
                     seed_scatter, seed_table_row, write_seed_scatter)
from .models import (PRESSURE_CONSTANTS, BlendedPressureModel, CohesiveModel, EtaCohesiveModel,
                     EtaStarModel, InertialModel, QuasistaticModel, blended_log_pressure,
                     blended_model, cohesive_model, eta_cohesive_model, eta_star_model,
                     inertial_model, quasistatic_model)
from .procedure import CalibrationResult, calibrate, fitted_parameter_set
from .report import (PARAMETER_COLUMNS, PARAMETER_FILE, comparison_table_markdown,
                     comparison_table_multi, format_value_error, parameter_rows,
                     update_parameter_sets, write_parameter_rows)
from .steps import (STEP_TABLE, STEPS, STRESS_VARY, CalibrationError, Step, StepFit,
                    fit_cohesive, fit_critical, fit_inertial, fit_quasistatic, fit_stress_ratio,
                    fit_stress_ratio_cohesive)

__all__ = [
    # steps and results
    "CalibrationError",
    "StepFit",
    "Step",
    "CalibrationResult",
    "STEPS",
    "STEP_TABLE",
    "STRESS_VARY",
    # models
    "PRESSURE_CONSTANTS",
    "InertialModel",
    "QuasistaticModel",
    "CohesiveModel",
    "BlendedPressureModel",
    "EtaStarModel",
    "EtaCohesiveModel",
    "inertial_model",
    "quasistatic_model",
    "cohesive_model",
    "blended_model",
    "eta_star_model",
    "eta_cohesive_model",
    "blended_log_pressure",
    # dataset
    "load_dataset",
    "with_error_estimators",
    "good_points",
    "log_pressure_sigma",
    "reference_set",
    "regime_shares",
    # errors
    "SEED_SCATTER_FILE",
    "SEED_REGIMES",
    "ERROR_ESTIMATORS",
    "load_seed_scatter",
    "seed_scatter",
    "row_as_replica",
    "pool_seed_replicas",
    "replica_errors",
    "rel_sd_error",
    "seed_table_row",
    "write_seed_scatter",
    # the steps
    "fit_inertial",
    "fit_quasistatic",
    "fit_cohesive",
    "fit_critical",
    "fit_stress_ratio",
    "fit_stress_ratio_cohesive",
    # procedure and report
    "calibrate",
    "fitted_parameter_set",
    "PARAMETER_FILE",
    "PARAMETER_COLUMNS",
    "format_value_error",
    "parameter_rows",
    "write_parameter_rows",
    "update_parameter_sets",
    "comparison_table_markdown",
    "comparison_table_multi",
]
