perturbations:
  - kind: sheet_current
    t_enter_s: 150
    t_exit_s: 1e400
    J_A_per_m2: 1e-6
    orientation_deg: 0
    thickness_m: 1000
    jump_nT: 10
