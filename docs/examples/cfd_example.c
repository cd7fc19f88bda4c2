/* The closures in a C solver's cell loop: for each cell of a column, the shear rate at which
 * the shear stress of the cohesive law equals the cell's stress (Newton on tau(gamma_hat) with
 * the analytic dtau/dgamma_hat), then the pressure and the stress ratio there.
 *
 *   INC=$(python -c "import cohesive_rheology as cr; print(cr.get_include())")
 *   cohesive-rheology export-c --set hookean-vdw --mu 0.1 > params.h
 *   gcc -std=c99 -O2 -I$INC -I. cfd_example.c -o cfd_example -lm && ./cfd_example
 */
#include <math.h>
#include <stdio.h>
#include "cohesive_rheology.h"
#include "params.h" /* static const cr_params cr_hookean_vdw_mu0p1 = {...} */

#define NCELL 6

int main(void)
{
    const cr_params *P = &cr_hookean_vdw_mu0p1;
    const double bond = 2e-5; /* Bo* */
    int i, it;
    printf("# phi tau gamma_hat p eta\n");
    for (i = 0; i < NCELL; ++i) {
        double phi = 0.58 + 0.006 * i;   /* the cell's volume fraction */
        double tau = 2e-5 * (1.0 + i);   /* its shear stress, tau d/k */
        double g = 1e-3, p, eta;         /* initial guess of the shear rate */
        for (it = 0; it < 100; ++it) {
            double e, e_phi, e_g, t, t_phi, t_g, step;
            cr_stress_derivatives(phi, g, bond, P, &e, &e_phi, &e_g, &t, &t_phi, &t_g);
            step = (t - tau) / t_g;
            /* damped in log(gamma_hat): keep the rate positive */
            if (step > 0.9 * g) step = 0.9 * g;
            g -= step;
            if (fabs(step) < 1e-14 * g) break;
        }
        cr_pressure_stress_ratio(phi, g, bond, P, &p, &eta);
        printf("%.17g %.17g %.17g %.17g %.17g\n", phi, tau, g, p, eta);
    }
    return 0;
}
