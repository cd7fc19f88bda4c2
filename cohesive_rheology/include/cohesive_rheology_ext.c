/*
 * cohesive_rheology_ext.c -- external-linkage wrappers of the static inline functions of
 * cohesive_rheology.h, for callers that cannot inline C: the Fortran module
 * cohesive_rheology.f90 (bind(C) interfaces), ctypes/cffi, other languages' FFIs.
 *
 *     gcc -O2 -c -I$(python -c "import cohesive_rheology as cr; print(cr.get_include())") \
 *         cohesive_rheology_ext.c
 *
 * Each cr_X_ext has the arguments of cr_X (parameters last, derivatives through pointers).
 */
#include "cohesive_rheology.h"

double cr_pressure_ext(double phi, double gamma_hat, double bond, const cr_params *params);
double cr_stress_ratio_ext(double phi, double gamma_hat, double bond, const cr_params *params);
double cr_shear_stress_ext(double phi, double gamma_hat, double bond, const cr_params *params);
void cr_pressure_stress_ratio_ext(double phi, double gamma_hat, double bond,
                                  const cr_params *params, double *p, double *eta);
void cr_pressure_derivatives_ext(double phi, double gamma_hat, double bond,
                                 const cr_params *params, double *p, double *dp_dphi,
                                 double *dp_dgamma);
void cr_stress_derivatives_ext(double phi, double gamma_hat, double bond,
                               const cr_params *params, double *eta, double *deta_dphi,
                               double *deta_dgamma, double *tau, double *dtau_dphi,
                               double *dtau_dgamma);
double cr_volume_fraction_ext(double p_hat, double gamma_hat, double bond,
                              const cr_params *params);
void cr_params_derive_ext(cr_params *params);
int cr_layout_version_ext(void);

double cr_pressure_ext(double phi, double gamma_hat, double bond, const cr_params *params)
{
    return cr_pressure(phi, gamma_hat, bond, params);
}

double cr_stress_ratio_ext(double phi, double gamma_hat, double bond, const cr_params *params)
{
    return cr_stress_ratio(phi, gamma_hat, bond, params);
}

double cr_shear_stress_ext(double phi, double gamma_hat, double bond, const cr_params *params)
{
    return cr_shear_stress(phi, gamma_hat, bond, params);
}

void cr_pressure_stress_ratio_ext(double phi, double gamma_hat, double bond,
                                  const cr_params *params, double *p, double *eta)
{
    cr_pressure_stress_ratio(phi, gamma_hat, bond, params, p, eta);
}

void cr_pressure_derivatives_ext(double phi, double gamma_hat, double bond,
                                 const cr_params *params, double *p, double *dp_dphi,
                                 double *dp_dgamma)
{
    cr_pressure_derivatives(phi, gamma_hat, bond, params, p, dp_dphi, dp_dgamma);
}

void cr_stress_derivatives_ext(double phi, double gamma_hat, double bond,
                               const cr_params *params, double *eta, double *deta_dphi,
                               double *deta_dgamma, double *tau, double *dtau_dphi,
                               double *dtau_dgamma)
{
    cr_stress_derivatives(phi, gamma_hat, bond, params, eta, deta_dphi, deta_dgamma, tau,
                          dtau_dphi, dtau_dgamma);
}

double cr_volume_fraction_ext(double p_hat, double gamma_hat, double bond,
                              const cr_params *params)
{
    return cr_volume_fraction(p_hat, gamma_hat, bond, params);
}

void cr_params_derive_ext(cr_params *params)
{
    cr_params_derive(params);
}

int cr_layout_version_ext(void)
{
    return CR_LAYOUT_VERSION;
}
