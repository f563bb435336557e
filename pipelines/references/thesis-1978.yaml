# The 1978 thesis's results (Robinson 1978; ../shared/docs/physics.md sec. 4.5, 4.6 and 5),
# each with the time it belongs to: the magnetometer-only attitude (the values without an
# instrument), then the star sensor's, which the thesis takes as truth. report.summary shows
# each row's own instrument's value in its reference column, and both in its comparison;
# poker-flat-1978.yaml names this file, reduce-flight.yaml names none.
larmor_references: 1
name: thesis-1978
doc: Robinson (1978), magnetometer-only and star-sensor attitude of the Poker Flat flight
instrument: magnetometer  # the instrument of every value below that names none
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

  # --- The star sensor (physics.md sec. 5), at the times the star stages report ---------------
  - { instrument: starsensor, quantity: omega_c, unit: deg/s, value: 44.32, sigma: 0.002 }
  # rho = 0.22 + 0.000074 t deg (+-0.03)
  - { instrument: starsensor, quantity: rho_0, unit: deg, value: 0.22, sigma: 0.03 }
  - { instrument: starsensor, quantity: rho_rate, unit: deg/s, value: 0.000074 }
  # RA = 243.75 - 1.72e-4 t deg, DE = 73.30 - 1.49e-4 t deg (+-0.02)
  - { instrument: starsensor, quantity: RA_C, t_s: 90, unit: deg, value: 243.73452, sigma: 0.02 }
  - { instrument: starsensor, quantity: DE_C, t_s: 90, unit: deg, value: 73.28659, sigma: 0.02 }
  - { instrument: starsensor, quantity: RA_C, t_s: 200, unit: deg, value: 243.7156, sigma: 0.02 }
  - { instrument: starsensor, quantity: DE_C, t_s: 200, unit: deg, value: 73.2702, sigma: 0.02 }
  - { instrument: starsensor, quantity: CRA, t_s: 200, unit: deg, value: 348.29, sigma: 0.2 }
  - { instrument: starsensor, quantity: SRA, t_s: 200, unit: deg, value: 135.72, sigma: 0.02 }
  # not in the thesis: CRA + SRA from the two above (mod 360), without a sigma
  - { instrument: starsensor, quantity: CRA_plus_SRA, t_s: 200, unit: deg, value: 124.01 }
  # omega_s = 847.97 - 4.6e-4 (t - 200) deg/s (+-0.05)
  - { instrument: starsensor, quantity: omega_s, t_s: 90, unit: deg/s, value: 848.0206, sigma: 0.05 }
  - { instrument: starsensor, quantity: omega_s, t_s: 200, unit: deg/s, value: 847.97, sigma: 0.05 }
