! The 1dof-friction model of LaGeSh (src/lagesh/models/files/1dof-friction.toml) at
! e = 0.1325 m, Fz = 10 kN, psi_fp = 0, omega_f = 1 rad/s, written for AUTO-07p: PAR(1) = V,
! PAR(2) = M_f (M_f = 0 is the thesis's 1dof). A cross-check of lagesh continuation, run by
! cross_check.auto; AUTO-07p is never a dependency of LaGeSh.
SUBROUTINE FUNC(NDIM,U,ICP,PAR,IJAC,F,DFDU,DFDP)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM, ICP(*), IJAC
  DOUBLE PRECISION, INTENT(IN) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(OUT) :: F(NDIM)
  DOUBLE PRECISION, INTENT(INOUT) :: DFDU(NDIM,NDIM), DFDP(NDIM,*)
  DOUBLE PRECISION :: psi, dpsi, y1, V, Mf, alpha, Fy, Mz, r5, r10, pi, ac
  DOUBLE PRECISION, PARAMETER :: kpsi=1d5, cpsi=50d0, Iz=1d0, K=-270d0, Fz=1d4, Cm=-2d0, Cf=20d0
  DOUBLE PRECISION, PARAMETER :: a=0.1d0, e=0.1325d0, sigma=0.3d0, wf=1d0
  pi = 4d0*ATAN(1d0)
  r5 = 5d0*pi/180d0
  r10 = 10d0*pi/180d0
  psi=U(1); dpsi=U(2); y1=U(3); V=PAR(1); Mf=PAR(2)
  alpha = ATAN(y1/sigma)
  ac = MAX(-r5, MIN(r5, alpha))
  Fy = Cf*Fz*ac
  IF (ABS(alpha) <= r10) THEN
    Mz = Fz*Cm*(r10/pi)*SIN(pi*alpha/r10)
  ELSE
    Mz = 0d0
  END IF
  F(1) = dpsi
  F(2) = (-kpsi*psi - cpsi*dpsi - Mf*TANH(dpsi/wf) + K/V*dpsi + Mz - e*Fy)/Iz
  F(3) = -V/sigma*y1 + V*SIN(psi) + (e - a)*dpsi*COS(psi)
END SUBROUTINE FUNC

SUBROUTINE STPNT(NDIM,U,PAR,T)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM
  DOUBLE PRECISION, INTENT(INOUT) :: U(NDIM),PAR(*)
  DOUBLE PRECISION, INTENT(IN) :: T
  PAR(1) = 30d0
  PAR(2) = 2d0
  U(1) = 0d0; U(2) = 0d0; U(3) = 0d0
END SUBROUTINE STPNT

SUBROUTINE BCND
END SUBROUTINE BCND
SUBROUTINE ICND
END SUBROUTINE ICND
SUBROUTINE FOPT
END SUBROUTINE FOPT
SUBROUTINE PVLS
END SUBROUTINE PVLS
