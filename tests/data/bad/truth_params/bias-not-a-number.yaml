bias:
  B0_nT: abc
  gamma_deg: 7.78
  psi0_deg: 22.6
