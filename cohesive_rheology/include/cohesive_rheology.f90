! cohesive_rheology.f90 -- Fortran 2003 interfaces to the closures of the cohesive dense-flow
! rheology of Gu, Chialvo & Sundaresan, Phys. Rev. E 90, 032206 (2014).
!
! The functions are those of the C header cohesive_rheology.h, called through the
! external-linkage wrappers of cohesive_rheology_ext.c (bind(C) interfaces; the header's
! functions are static inline). Build, with INC the folder given by
!     python -c "import cohesive_rheology as cr; print(cr.get_include())"
!     gcc -O2 -c -I$INC $INC/cohesive_rheology_ext.c
!     gfortran -O2 -c $INC/cohesive_rheology.f90
!     gfortran -O2 my_solver.f90 cohesive_rheology.o cohesive_rheology_ext.o -lm
!
! Same names and argument order as in C (parameters last, derivatives as intent(out)
! arguments); scaled units (d = rho_s = k = 1), equation numbers of the paper. Parameters of a
! named set: `cohesive-rheology export-fortran --set hookean-vdw --mu 0.1` prints a
! type(cr_params) named constant with the provenance of every value.
!
! NO INPUT VALIDATION: out-of-range or NaN inputs give NaN, inf or meaningless numbers. Valid
! domain: 0 < phi < 0.74, gamma_hat = 0 or 1e-100 <= gamma_hat <= 100, 0 <= bond <= 1. At
! gamma_hat = 0 (a cell at rest) every function returns the static limit (the limit
! gamma_hat -> 0+, cohesive_rheology.static_limit).
module cohesive_rheology
  use, intrinsic :: iso_c_binding, only: c_double, c_int
  implicit none
  private
  public :: cr_params, c_double, cr_layout_version, cr_contact_hookean, cr_contact_hertz, &
            cr_cohesion_vdw, cr_cohesion_rognon
  public :: cr_pressure, cr_stress_ratio, cr_shear_stress, cr_pressure_stress_ratio, &
            cr_pressure_derivatives, cr_stress_derivatives, cr_volume_fraction, cr_params_derive

  integer, parameter :: cr_layout_version = 1
  real(c_double), parameter :: cr_contact_hookean = 0.0_c_double, cr_contact_hertz = 1.0_c_double
  real(c_double), parameter :: cr_cohesion_vdw = 0.0_c_double, cr_cohesion_rognon = 1.0_c_double

  ! The layout of struct cr_params in cohesive_rheology.h (and of cohesive_rheology.jit.pack).
  type, bind(C) :: cr_params
     real(c_double) :: phi_c, chi, eps, alpha_qs, alpha_int, alpha_inert, phi_a, alpha_coh1, &
                       alpha_coh2, eta_s, I_0, alpha_1, beta_1, gamma_hat_0, alpha_2, beta_2, &
                       alpha_3, alpha_4, alpha_5
     real(c_double) :: contact, cohesion
     real(c_double) :: m_int, m_coh, I_0_pow_beta_1, gamma_hat_0_pow_beta_2, layout
  end type cr_params

  interface
     ! Blended pressure, Eq. (10); gamma_hat = 0 gives the static limit.
     function cr_pressure(phi, gamma_hat, bond, params) result(p) bind(C, name="cr_pressure_ext")
       import :: c_double, cr_params
       real(c_double), value :: phi, gamma_hat, bond
       type(cr_params), intent(in) :: params
       real(c_double) :: p
     end function cr_pressure

     ! Stress ratio eta = tau / p, Eqs. (13)-(15) with (19), (25) or (26).
     function cr_stress_ratio(phi, gamma_hat, bond, params) result(eta) &
          bind(C, name="cr_stress_ratio_ext")
       import :: c_double, cr_params
       real(c_double), value :: phi, gamma_hat, bond
       type(cr_params), intent(in) :: params
       real(c_double) :: eta
     end function cr_stress_ratio

     ! Shear stress tau = eta p.
     function cr_shear_stress(phi, gamma_hat, bond, params) result(tau) &
          bind(C, name="cr_shear_stress_ext")
       import :: c_double, cr_params
       real(c_double), value :: phi, gamma_hat, bond
       type(cr_params), intent(in) :: params
       real(c_double) :: tau
     end function cr_shear_stress

     ! Pressure and stress ratio in one call.
     subroutine cr_pressure_stress_ratio(phi, gamma_hat, bond, params, p, eta) &
          bind(C, name="cr_pressure_stress_ratio_ext")
       import :: c_double, cr_params
       real(c_double), value :: phi, gamma_hat, bond
       type(cr_params), intent(in) :: params
       real(c_double), intent(out) :: p, eta
     end subroutine cr_pressure_stress_ratio

     ! Pressure and its derivatives d p/d phi, d p/d gamma_hat.
     subroutine cr_pressure_derivatives(phi, gamma_hat, bond, params, p, dp_dphi, dp_dgamma) &
          bind(C, name="cr_pressure_derivatives_ext")
       import :: c_double, cr_params
       real(c_double), value :: phi, gamma_hat, bond
       type(cr_params), intent(in) :: params
       real(c_double), intent(out) :: p, dp_dphi, dp_dgamma
     end subroutine cr_pressure_derivatives

     ! eta and tau = eta p with their d/d phi and d/d gamma_hat.
     subroutine cr_stress_derivatives(phi, gamma_hat, bond, params, eta, deta_dphi, &
          deta_dgamma, tau, dtau_dphi, dtau_dgamma) bind(C, name="cr_stress_derivatives_ext")
       import :: c_double, cr_params
       real(c_double), value :: phi, gamma_hat, bond
       type(cr_params), intent(in) :: params
       real(c_double), intent(out) :: eta, deta_dphi, deta_dgamma, tau, dtau_dphi, dtau_dgamma
     end subroutine cr_stress_derivatives

     ! Volume fraction at which the pressure equals p_hat (NaN off the monotone branch).
     function cr_volume_fraction(p_hat, gamma_hat, bond, params) result(phi) &
          bind(C, name="cr_volume_fraction_ext")
       import :: c_double, cr_params
       real(c_double), value :: p_hat, gamma_hat, bond
       type(cr_params), intent(in) :: params
       real(c_double) :: phi
     end function cr_volume_fraction

     ! Fill the derived fields (m_int, m_coh, I_0_pow_beta_1, ...) of a hand-made cr_params.
     subroutine cr_params_derive(params) bind(C, name="cr_params_derive_ext")
       import :: cr_params
       type(cr_params), intent(inout) :: params
     end subroutine cr_params_derive
  end interface
end module cohesive_rheology
