# The 1978 thesis's magnetometer-only results (Robinson 1978; ../shared/docs/physics.md sec. 4.5,
# 4.6 and 5), each with the time it belongs to. report.summary shows them in its reference
# column; poker-flat-1978.yaml names this file, reduce-flight.yaml names none.
larmor_references: 1
name: thesis-1978
doc: Robinson (1978), magnetometer-only attitude of the Poker Flat flight
values:
  - { quantity: omega_c, unit: deg/s, value: 44.25, sigma: 0.10 }
  # rho = 0.22 + 0.000076 t deg
  - { quantity: rho_0, unit: deg, value: 0.22 }
  - { quantity: rho_rate, unit: deg/s, value: 0.000076 }
  # theta_c = 45.206 - 0.00801 t deg
  - { quantity: theta_c_0, unit: deg, value: 45.206 }
  - { quantity: theta_c_rate, unit: deg/s, value: -0.00801 }
  - { quantity: CRA, t_s: 200, unit: deg, value: 345.32 }
  - { quantity: SRA, t_s: 200, unit: deg, value: 137.5 }
  # eq. 3-8, omega_s = 848.079 - 0.5999e-3 t + 0.24e-6 t^2 deg/s, at 200 s
  - { quantity: omega_s, t_s: 200, unit: deg/s, value: 847.96862 }
  # C from the two cones at 90 s raised until they touched (sec. 4.6). The thesis's zenith
  # angle and azimuth do not follow from its own RA/DE at 90 s (an offset like 13 minutes of
  # sidereal time); score against RA/DE.
  - { quantity: RA_C, t_s: 90, unit: deg, value: 251.84 }
  - { quantity: DE_C, t_s: 90, unit: deg, value: 75.11 }
  - { quantity: zenith_C, t_s: 90, unit: deg, value: 31.85 }
  - { quantity: azimuth_C, t_s: 90, unit: deg, value: 28.09 }
