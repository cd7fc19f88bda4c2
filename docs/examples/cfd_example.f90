! The closures in a Fortran solver's cell loop: for each cell of a column, the shear rate at
! which the shear stress of the cohesive law equals the cell's stress (Newton on tau(gamma_hat)
! with the analytic dtau/dgamma_hat), then the pressure and the stress ratio there.
!
!   INC=$(python -c "import cohesive_rheology as cr; print(cr.get_include())")
!   cohesive-rheology export-fortran --set hookean-vdw --mu 0.1 > params.inc
!   gcc -O2 -c -I$INC $INC/cohesive_rheology_ext.c
!   gfortran -O2 -c $INC/cohesive_rheology.f90
!   gfortran -O2 -I. cfd_example.f90 cohesive_rheology.o cohesive_rheology_ext.o -lm
program cfd_example
  use cohesive_rheology
  implicit none
  include "params.inc"   ! type(cr_params), parameter :: cr_hookean_vdw_mu0p1 = ...
  integer, parameter :: ncell = 6
  real(c_double), parameter :: bond = 2e-5_c_double   ! Bo*
  real(c_double) :: phi, tau, g, p, eta, e, e_phi, e_g, t, t_phi, t_g, step
  integer :: i, it
  write (*, '(a)') "# phi tau gamma_hat p eta"
  do i = 0, ncell - 1
     phi = 0.58_c_double + 0.006_c_double * i   ! the cell's volume fraction
     tau = 2e-5_c_double * (1 + i)              ! its shear stress, tau d/k
     g = 1e-3_c_double                          ! initial guess of the shear rate
     do it = 1, 100
        call cr_stress_derivatives(phi, g, bond, cr_hookean_vdw_mu0p1, e, e_phi, e_g, &
             t, t_phi, t_g)
        step = min((t - tau) / t_g, 0.9_c_double * g)   ! damped: keep the rate positive
        g = g - step
        if (abs(step) < 1e-14_c_double * g) exit
     end do
     call cr_pressure_stress_ratio(phi, g, bond, cr_hookean_vdw_mu0p1, p, eta)
     write (*, '(5es25.16e3)') phi, tau, g, p, eta
  end do
end program cfd_example
