/*
 * cohesive_rheology.h -- the closures of the cohesive dense-flow rheology of Gu, Chialvo &
 * Sundaresan, Phys. Rev. E 90, 032206 (2014), as C99 header-only static inline functions.
 *
 * Part of the Python package cohesive_rheology; find this folder with
 *     python -c "import cohesive_rheology as cr; print(cr.get_include())"
 * and compile with -I<that folder> -lm. Depends on <math.h> only; compiles as C99 and as C++.
 *
 * Scaled units (d = rho_s = k = 1): phi volume fraction, gamma_hat the scaled shear rate
 * (gdot d / sqrt(k/(rho_s d)) Hookean, gdot d / sqrt(k/rho_s) Hertz), bond the modified Bond
 * number Bo*, pressures p d/k (Hookean) or p/k (Hertz). The equation numbers are the paper's.
 *
 * The numpy functions of cohesive_rheology.closures are the reference; the package's test suite
 * checks these functions (and the numba functions of cohesive_rheology.jit, which are the same
 * code) against them to 1e-12 relative on 1e5 random points per parameter set.
 *
 * NO INPUT VALIDATION: out-of-range or NaN inputs give NaN, inf or meaningless numbers. The
 * valid domain is 0 < phi < 0.74, gamma_hat = 0 or 1e-100 <= gamma_hat <= 100, 0 <= bond <= 1.
 * At gamma_hat == 0 (a cell at rest) every function returns the static limit (cr_static_limit),
 * the limit gamma_hat -> 0+ of cohesive_rheology.static_limit; its gamma_hat-derivatives are
 * one-sided and may be +-inf.
 *
 * Parameters: fill a cr_params from a named set with
 *     cohesive-rheology export-c --set hookean-vdw --mu 0.1
 * (prints a static const initializer with the provenance of every value), or set the 19 model
 * constants by hand and call cr_params_derive(). The struct holds doubles only, in the layout of
 * cohesive_rheology.jit.pack(), so a numpy parameter vector can be passed as a cr_params *.
 */
#ifndef COHESIVE_RHEOLOGY_H
#define COHESIVE_RHEOLOGY_H

#include <math.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Version of the cr_params layout (field `layout`; jit.LAYOUT_VERSION in Python). */
#define CR_LAYOUT_VERSION 1
#define CR_CONTACT_HOOKEAN 0.0
#define CR_CONTACT_HERTZ 1.0
#define CR_COHESION_VDW 0.0
#define CR_COHESION_ROGNON 1.0

typedef struct cr_params {
    /* model constants, Table I and Sec. VI (cohesive_rheology.parameters.MODEL_CONSTANTS) */
    double phi_c;       /* critical volume fraction, Eqs. (7)-(12) */
    double chi;         /* inertial exponent, Eq. (9) */
    double eps;         /* quasistatic exponent, Eq. (7) */
    double alpha_qs;    /* Eq. (7) */
    double alpha_int;   /* Eq. (8) */
    double alpha_inert; /* Eq. (9) */
    double phi_a;       /* Eq. (11) */
    double alpha_coh1;  /* Eq. (11) */
    double alpha_coh2;  /* Eq. (12) */
    double eta_s;       /* Eq. (14) */
    double I_0;         /* Eq. (14) */
    double alpha_1;     /* Eq. (14) */
    double beta_1;      /* Eq. (14) */
    double gamma_hat_0; /* Eq. (15) */
    double alpha_2;     /* Eq. (15) */
    double beta_2;      /* Eq. (15) */
    double alpha_3;     /* Eqs. (19), (25) (vdW; 0 for Rognon) */
    double alpha_4;     /* Eqs. (19), (25), (26) */
    double alpha_5;     /* Eq. (26) (Rognon; 0 for vdW) */
    /* models */
    double contact;     /* CR_CONTACT_HOOKEAN or CR_CONTACT_HERTZ (units only) */
    double cohesion;    /* CR_COHESION_VDW or CR_COHESION_ROGNON */
    /* derived by cr_params_derive() */
    double m_int;       /* 2 eps / (eps + chi), Eq. (8) */
    double m_coh;       /* eps / (eps + chi), Eq. (12) */
    double I_0_pow_beta_1;
    double gamma_hat_0_pow_beta_2;
    double layout;      /* CR_LAYOUT_VERSION */
} cr_params;

/* Fill the derived fields of a cr_params whose 19 constants and 2 model codes are set. */
static inline void cr_params_derive(cr_params *params)
{
    params->m_int = 2.0 * params->eps / (params->eps + params->chi);
    params->m_coh = params->eps / (params->eps + params->chi);
    params->I_0_pow_beta_1 = pow(params->I_0, params->beta_1);
    params->gamma_hat_0_pow_beta_2 = pow(params->gamma_hat_0, params->beta_2);
    params->layout = CR_LAYOUT_VERSION;
}

/* x^a for x >= 0 (0^a = 0 for a > 0), exact for the exponents 1, 3/2 and 2 of the sets. */
static inline double cr__pow(double x, double a)
{
    if (a == 1.0) return x;
    if (a == 2.0) return x * x;
    if (a == 1.5) return x * sqrt(x);
    return exp(a * log(x));
}

/* p_int + p_coh,2, Eqs. (8) and (12). */
static inline double cr__branch_b(double gamma_hat, double bond, const cr_params *P)
{
    double bb = P->alpha_int * exp(P->m_int * log(gamma_hat));
    if (bond > 0.0) bb += P->alpha_coh2 * exp(P->m_coh * log(bond));
    return bb;
}

/* Blended pressure, Eq. (10) (Eq. 6 at Bo* = 0); gamma_hat = 0 gives the static limit. */
static inline double cr_pressure(double phi, double gamma_hat, double bond, const cr_params *params)
{
    const cr_params *P = params;
    double bb = cr__branch_b(gamma_hat, bond, P);
    double d = phi - P->phi_c;
    double s, a, den;
    if (d >= 0.0) return P->alpha_qs * cr__pow(d, P->eps) + bb;
    s = -d;
    a = P->alpha_inert * gamma_hat * gamma_hat * exp(-P->chi * log(s));
    if (bond > 0.0) a += P->alpha_coh1 * bond * fabs(phi - P->phi_a) / s;
    den = a + bb;
    return den > 0.0 ? a / den * bb : 0.0;
}

/* K(phi) and dK/dphi, eta = eta* + K Bo* W / p: alpha_3 phi (vdW) or alpha_5 (phi - phi_a) phi. */
static inline double cr__cohesion_k(double phi, const cr_params *P, double *dk)
{
    if (P->cohesion == CR_COHESION_ROGNON) {
        if (dk) *dk = P->alpha_5 * (2.0 * phi - P->phi_a);
        return P->alpha_5 * (phi - P->phi_a) * phi;
    }
    if (dk) *dk = P->alpha_3;
    return P->alpha_3 * phi;
}

/* Eqs. (13)-(15) with I = gamma_hat / sqrt(p), plus Eq. (19)/(25) or (26). */
static inline double cr__eta_from_p(double phi, double gamma_hat, double bond, double p,
                                    const cr_params *P)
{
    double x = cr__pow(gamma_hat / sqrt(p), P->beta_1);
    double eta = P->alpha_1 * (x / (x + P->I_0_pow_beta_1)) + P->eta_s;
    double y = cr__pow(gamma_hat, P->beta_2);
    eta -= P->alpha_2 * (y / (y + P->gamma_hat_0_pow_beta_2));
    if (bond > 0.0) {
        double c = P->alpha_4 * sqrt(bond);
        double k = cr__cohesion_k(phi, P, (double *)0);
        eta += k * bond / p * (c / (gamma_hat + c));
    }
    return eta;
}

/* ---- the static limit (gamma_hat = 0): cells at rest ------------------------------------ */

/* The closures at rest and their derivatives (the limits gamma_hat -> 0+). */
typedef struct cr_static {
    double p, dp_dphi, dp_dgamma;
    double eta, deta_dphi, deta_dgamma;
    double tau, dtau_dphi, dtau_dgamma;
} cr_static;

/* lim_{g -> 0+} coef g^expo */
static inline double cr__at_zero(double coef, double expo)
{
    if (expo > 0.0) return 0.0;
    if (expo == 0.0) return coef;
    if (coef == 0.0) return 0.0;
    return coef > 0.0 ? HUGE_VAL : -HUGE_VAL;
}

static inline double cr__signed_inf(double x)
{
    if (x == 0.0) return 0.0;
    return x > 0.0 ? HUGE_VAL : -HUGE_VAL;
}

/* p, dp/dphi, dp/dgamma_hat at gamma_hat = 0. */
static inline void cr__static_pressure(double phi, double bond, const cr_params *P, double *p,
                                       double *dp_dphi, double *dp_dgamma)
{
    double m = P->m_int, eps = P->eps;
    double dbb0 = cr__at_zero(P->alpha_int * m, m - 1.0);
    double bb = bond > 0.0 ? P->alpha_coh2 * exp(P->m_coh * log(bond)) : 0.0;
    double s, a = 0.0, da_dphi = 0.0, den, r, q;
    if (phi >= P->phi_c) {
        s = phi - P->phi_c;
        *p = P->alpha_qs * cr__pow(s, eps) + bb;
        if (s > 0.0) *dp_dphi = P->alpha_qs * eps * exp((eps - 1.0) * log(s));
        else if (eps < 1.0) *dp_dphi = HUGE_VAL;
        else if (eps == 1.0) *dp_dphi = P->alpha_qs;
        else *dp_dphi = 0.0;
        *dp_dgamma = dbb0;
        return;
    }
    s = P->phi_c - phi;
    if (bond > 0.0) {
        double dist = phi - P->phi_a;
        double cb = P->alpha_coh1 * bond;
        double sign = dist > 0.0 ? 1.0 : (dist < 0.0 ? -1.0 : 0.0);
        a = cb * fabs(dist) / s;
        da_dphi = cb * sign / s + a / s;
    }
    den = a + bb;
    if (den > 0.0) { r = a / den; q = bb / den; } else { r = 0.0; q = 0.0; }
    *p = bb * r;
    *dp_dphi = q * q * da_dphi;
    *dp_dgamma = r > 0.0 ? (isinf(dbb0) ? HUGE_VAL : r * r * dbb0) : 0.0;
}

/* The static limit of every closure (as cohesive_rheology.static_limit): eta0 = eta_s +
 * K Bo* / p0 where the packing carries load at rest, eta_hard(I_B) below phi_c without cohesion;
 * one-sided gamma_hat-derivatives, which may be +-inf. The functions below return these values
 * at gamma_hat == 0. */
static inline void cr_static_limit(double phi, double bond, const cr_params *params,
                                   cr_static *out)
{
    const cr_params *P = params;
    double p0, p_phi, p_g;
    double chi = P->chi, m = P->m_int, a1 = P->alpha_1, b1 = P->beta_1, c1 = P->I_0_pow_beta_1;
    double a_int = P->alpha_int;
    int below, loaded, inert_held, at_phi_c, coh;
    double s, i_rest = 0.0, x, h0, dh0, dsoft0, kb = 0.0, dkb = 0.0, dw0 = 0.0, k = 0.0, dk = 0.0;
    double hard_phi, coh_phi = 0.0, hard_g, coef_c, expo_c, coh_g = 0.0, i_dh, tau_g_hard;
    cr__static_pressure(phi, bond, P, &p0, &p_phi, &p_g);
    below = phi < P->phi_c;
    loaded = p0 > 0.0;
    inert_held = below && !loaded;        /* p0 = 0 below phi_c: I -> I_B */
    at_phi_c = !below && !loaded;         /* phi = phi_c, Bo* = 0: p = p_int -> 0 */
    s = below ? P->phi_c - phi : 1.0;
    if (inert_held) i_rest = exp(0.5 * chi * log(s)) / sqrt(P->alpha_inert);
    x = cr__pow(i_rest, b1);
    h0 = P->eta_s + a1 * x / (c1 + x);
    if (i_rest > 0.0) dh0 = a1 * b1 * cr__pow(i_rest, b1 - 1.0) * c1 / ((c1 + x) * (c1 + x));
    else dh0 = cr__at_zero(a1 * b1 / c1, b1 - 1.0);
    dsoft0 = cr__at_zero(P->alpha_2 * P->beta_2 / P->gamma_hat_0_pow_beta_2, P->beta_2 - 1.0);
    coh = bond > 0.0;
    if (coh) {
        k = cr__cohesion_k(phi, P, &dk);
        kb = k * bond;
        dkb = dk * bond;
        dw0 = -1.0 / (P->alpha_4 * sqrt(bond));
    }
    out->p = p0;
    out->dp_dphi = p_phi;
    out->dp_dgamma = p_g;
    out->eta = h0 + (kb == 0.0 ? 0.0 : kb / p0);
    out->tau = h0 * p0 + kb;
    /* d/d phi */
    hard_phi = inert_held ? dh0 * (-0.5 * chi) * i_rest / s : 0.0;
    if (at_phi_c) {
        if (isinf(p_phi)) hard_phi = -HUGE_VAL;
        else if (p_phi == 0.0) hard_phi = 0.0;
        else hard_phi = cr__at_zero(-0.5 * a1 * b1 / c1 * pow(a_int, -0.5 * b1 - 1.0) * p_phi,
                                    (1.0 - 0.5 * m) * b1 - m);
    }
    if (coh && loaded) coh_phi = (dkb - (kb == 0.0 ? 0.0 : kb * p_phi) / p0) / p0;
    else if (coh) coh_phi = cr__signed_inf(dk - k * chi / s);
    out->deta_dphi = hard_phi + coh_phi;
    /* d/d gamma_hat */
    hard_g = loaded ? dh0 / sqrt(p0) : 0.0;
    if (inert_held && !coh)
        hard_g = dh0 * cr__at_zero((2.0 - m) / (2.0 * a_int * (i_rest > 0.0 ? i_rest : 1.0)),
                                   1.0 - m);
    coef_c = a1 * b1 / c1 * (1.0 - 0.5 * m) * pow(a_int, -0.5 * b1);
    expo_c = (1.0 - 0.5 * m) * b1 - 1.0;
    if (at_phi_c) hard_g = cr__at_zero(coef_c, expo_c);
    if (coh && loaded) coh_g = kb == 0.0 ? 0.0 : kb * (dw0 - p_g / p0) / p0;
    else if (coh) coh_g = -cr__signed_inf(kb);
    out->deta_dgamma = hard_g - dsoft0 + coh_g;
    /* tau = eta* p + K Bo* W, differentiated in that grouping (no inf - inf) */
    i_dh = i_rest > 0.0 ? i_rest * dh0 : 0.0;
    out->dtau_dphi = (p_phi == 0.0 ? 0.0 : p_phi * (h0 - 0.5 * i_dh)) + dkb;
    tau_g_hard = loaded ? sqrt(p0) * dh0 : 0.0;
    if (at_phi_c) tau_g_hard = cr__at_zero(a_int * coef_c, expo_c + m);
    out->dtau_dgamma = tau_g_hard + (p_g == 0.0 ? 0.0 : p_g * h0) - p0 * dsoft0
                       + (kb == 0.0 ? 0.0 : kb * dw0);
}

/* Stress ratio eta = tau / p, Eqs. (13)-(15) with Eq. (19), (25) or (26). */
static inline double cr_stress_ratio(double phi, double gamma_hat, double bond,
                                     const cr_params *params)
{
    double p;
    if (gamma_hat == 0.0) {
        cr_static st;
        cr_static_limit(phi, bond, params, &st);
        return st.eta;
    }
    p = cr_pressure(phi, gamma_hat, bond, params);
    return cr__eta_from_p(phi, gamma_hat, bond, p, params);
}

/* Scaled shear stress tau = eta p. */
static inline double cr_shear_stress(double phi, double gamma_hat, double bond,
                                     const cr_params *params)
{
    double p;
    if (gamma_hat == 0.0) {
        cr_static st;
        cr_static_limit(phi, bond, params, &st);
        return st.tau;
    }
    p = cr_pressure(phi, gamma_hat, bond, params);
    return cr__eta_from_p(phi, gamma_hat, bond, p, params) * p;
}

/* Pressure and stress ratio in one call (the pressure computed once). */
static inline void cr_pressure_stress_ratio(double phi, double gamma_hat, double bond,
                                            const cr_params *params, double *p, double *eta)
{
    double pp;
    if (gamma_hat == 0.0) {
        cr_static st;
        cr_static_limit(phi, bond, params, &st);
        *p = st.p;
        *eta = st.eta;
        return;
    }
    pp = cr_pressure(phi, gamma_hat, bond, params);
    *p = pp;
    *eta = cr__eta_from_p(phi, gamma_hat, bond, pp, params);
}

/* Pressure (Eq. 10) and its derivatives d p/d phi, d p/d gamma_hat. At
 * phi == phi_c the quasistatic-side derivative (+inf when eps < 1). */
static inline void cr_pressure_derivatives(double phi, double gamma_hat, double bond,
                                           const cr_params *params, double *p,
                                           double *dp_dphi, double *dp_dgamma)
{
    const cr_params *P = params;
    double m = P->m_int, eps = P->eps;
    double lg = log(gamma_hat);
    double bb = P->alpha_int * exp(m * lg);
    double dbb_dg = P->alpha_int * m * exp((m - 1.0) * lg);
    double s, sc, a, da_dphi, da_dg, den, r, q;
    if (gamma_hat == 0.0) {
        cr__static_pressure(phi, bond, P, p, dp_dphi, dp_dgamma);
        return;
    }
    if (bond > 0.0) bb += P->alpha_coh2 * exp(P->m_coh * log(bond));
    if (phi >= P->phi_c) {
        s = phi - P->phi_c;
        *p = P->alpha_qs * cr__pow(s, eps) + bb;
        if (s > 0.0) *dp_dphi = P->alpha_qs * eps * exp((eps - 1.0) * log(s));
        else if (eps < 1.0) *dp_dphi = HUGE_VAL;
        else if (eps == 1.0) *dp_dphi = P->alpha_qs;
        else *dp_dphi = 0.0;
        *dp_dgamma = dbb_dg;
        return;
    }
    s = P->phi_c - phi;
    sc = exp(P->chi * log(s));
    a = P->alpha_inert * gamma_hat * gamma_hat / sc;
    da_dphi = a * P->chi / s;
    da_dg = 2.0 * P->alpha_inert * gamma_hat / sc;
    if (bond > 0.0) {
        double dist = phi - P->phi_a;
        double cb = P->alpha_coh1 * bond;
        double sign = dist > 0.0 ? 1.0 : (dist < 0.0 ? -1.0 : 0.0);
        a += cb * fabs(dist) / s;
        da_dphi += cb * sign / s + cb * fabs(dist) / (s * s);
    }
    den = a + bb;
    if (den > 0.0) { r = a / den; q = bb / den; } else { r = 0.0; q = 0.0; }
    *p = bb * r;
    *dp_dphi = q * q * da_dphi;
    *dp_dgamma = q * q * da_dg + r * r * dbb_dg;
}

/* eta and tau = eta p with d/d phi and d/d gamma_hat. */
static inline void cr_stress_derivatives(double phi, double gamma_hat, double bond,
                                         const cr_params *params, double *eta,
                                         double *deta_dphi, double *deta_dgamma, double *tau,
                                         double *dtau_dphi, double *dtau_dgamma)
{
    const cr_params *P = params;
    double p, p_phi, p_g, sp, inert, di_dphi, di_dg, xi, c1, h, dh_di, xg, c2, soft, dsoft_dg;
    double e, e_phi, e_g;
    double b1 = P->beta_1, b2 = P->beta_2;
    if (gamma_hat == 0.0) {
        cr_static st;
        cr_static_limit(phi, bond, P, &st);
        *eta = st.eta;
        *deta_dphi = st.deta_dphi;
        *deta_dgamma = st.deta_dgamma;
        *tau = st.tau;
        *dtau_dphi = st.dtau_dphi;
        *dtau_dgamma = st.dtau_dgamma;
        return;
    }
    cr_pressure_derivatives(phi, gamma_hat, bond, P, &p, &p_phi, &p_g);
    sp = sqrt(p);
    inert = gamma_hat / sp;
    di_dphi = -0.5 * inert / p * p_phi;
    di_dg = 1.0 / sp - 0.5 * inert / p * p_g;
    xi = cr__pow(inert, b1);
    c1 = P->I_0_pow_beta_1;
    h = P->eta_s + P->alpha_1 * xi / (c1 + xi);
    dh_di = P->alpha_1 * b1 * cr__pow(inert, b1 - 1.0) * c1 / ((c1 + xi) * (c1 + xi));
    xg = cr__pow(gamma_hat, b2);
    c2 = P->gamma_hat_0_pow_beta_2;
    soft = P->alpha_2 * xg / (c2 + xg);
    dsoft_dg = P->alpha_2 * b2 * cr__pow(gamma_hat, b2 - 1.0) * c2 / ((c2 + xg) * (c2 + xg));
    e = h - soft;
    e_phi = dh_di * di_dphi;
    e_g = dh_di * di_dg - dsoft_dg;
    if (bond > 0.0) {
        double dk, k = cr__cohesion_k(phi, P, &dk);
        double c = P->alpha_4 * sqrt(bond);
        double w = c / (gamma_hat + c);
        double dw = -c / ((gamma_hat + c) * (gamma_hat + c));
        e += k * bond * w / p;
        e_phi += bond * w * ((dk - k * (p_phi / p)) / p);
        e_g += k * bond * ((dw - w * (p_g / p)) / p);
    }
    *eta = e;
    *deta_dphi = e_phi;
    *deta_dgamma = e_g;
    *tau = e * p;
    *dtau_dphi = e_phi * p + e * p_phi;
    *dtau_dgamma = e_g * p + e * p_g;
}

/* log a(s) - log a_target and its derivative in u = log s (Eqs. 9 + 11 below phi_c). */
static inline double cr__log_a_residual(double u, double log_target, double g2a, double cb,
                                        double smax, double chi, double *df)
{
    double s = exp(u);
    double t1 = g2a * exp(-chi * u);
    double t2 = cb * (smax - s) / s;
    double a = t1 + t2;
    *df = (-chi * t1 - cb * smax / s) / a;
    return log(a) - log_target;
}

/* Volume fraction at which the blended pressure (Eq. 10) equals p_hat, on the
 * monotone branch (phi > phi_a when bond > 0); NaN where that branch does not reach p_hat. */
static inline double cr_volume_fraction(double p_hat, double gamma_hat, double bond,
                                        const cr_params *params)
{
    const cr_params *P = params;
    double phi_c = P->phi_c, chi = P->chi;
    double bb = cr__branch_b(gamma_hat, bond, P);
    double a_target, g2a, smax, cb, lt, hi, lo, f_hi, f_lo, u, f, df, un;
    int it;
    if (p_hat >= bb) {
        double x = p_hat - bb > 0.0 ? p_hat - bb : 0.0;
        return phi_c + exp(log(x / P->alpha_qs) / P->eps);
    }
    a_target = p_hat * bb / (bb - p_hat);
    g2a = P->alpha_inert * gamma_hat * gamma_hat;
    if (!(bond > 0.0)) return phi_c - exp(log(g2a / a_target) / chi);
    smax = phi_c - P->phi_a;
    cb = P->alpha_coh1 * bond;
    if (g2a == 0.0) return phi_c - cb * smax / (a_target + cb); /* at rest */
    lt = log(a_target);
    hi = log(smax);
    lo = log(smax * 1e-15);
    f_hi = cr__log_a_residual(hi, lt, g2a, cb, smax, chi, &df);
    if (f_hi > 0.0) return NAN;
    f_lo = cr__log_a_residual(lo, lt, g2a, cb, smax, chi, &df);
    if (f_lo < 0.0) return NAN;
    if (f_hi == 0.0) return phi_c - smax;
    /* the residual decreases in u = log s; start at the root of the dominant term */
    u = g2a > 0.0 ? -(lt - log(g2a)) / chi : hi;
    u = u < lo ? lo : (u > hi ? hi : u);
    for (it = 0; it < 200; ++it) {
        f = cr__log_a_residual(u, lt, g2a, cb, smax, chi, &df);
        if (f > 0.0) lo = u;
        else if (f < 0.0) hi = u;
        else break;
        un = u - f / df;
        if (!(lo < un && un < hi)) un = 0.5 * (lo + hi);
        if (fabs(un - u) <= 1e-15 * fabs(u) + 1e-300 || hi - lo <= 4e-16 * fabs(u)) {
            u = un;
            break;
        }
        u = un;
    }
    return phi_c - exp(u);
}

#ifdef __cplusplus
}
#endif

#endif /* COHESIVE_RHEOLOGY_H */
