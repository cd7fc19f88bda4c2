"""Draw every redrawn paper figure: python validation/fig_all.py"""
import importlib

for name in ("fig01_pressure_regimes", "fig03_coordination", "fig06_regime_collapse",
             "fig07_pressure_collapse", "fig09_cohesive_pressure", "fig10_pressure_at_phic",
             "fig11_stress_ratio", "fig12_stress_ratio_collapse"):
    importlib.import_module(name).main()
