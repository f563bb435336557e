# A 1978-like flight with the strong coning of the earlier Rice flights: rho = 3 deg and
# omega_c = 9 deg/s (coning period 40 s), for testing reductions where the no-coning
# approximation of physics.md sec. 4.2 is stressed (its error grows with rho and omega_c/omega_s).
# Everything else is the 1978 scenario (poker-flat-1978.yaml, which documents every key), with
# a shorter data window (70-230 s: four coning periods) so a run stays quick.
name: rice-rho3-simulated
launch_utc: 1978-03-09T08:13:10Z
site: { lat_deg: 65.12, lon_deg: -147.48, height_m: 200 }
station: { lat_deg: 65.12, lon_deg: -147.48, height_m: 200 }
trajectory:
  apogee_time_s: 292
  apogee_height_m: 310000
  azimuth_deg: 28
  horizontal_speed_m_per_s: 469
  margin_s: 10
  row_interval_s: 1
attitude:
  t_ref_s: 200
  RA_C_deg: [243.75, -1.72e-4]
  DE_C_deg: [73.30, -1.49e-4]
  rho_deg: 3.0
  omega_c_deg_per_s: 9.0
  omega_s_deg_per_s: [847.97, -4.6e-4]
  CRA_ref_deg: 348.29
  SRA_ref_deg: 135.72
# f_ref: mid-way between the largest per-spin minimum and the smallest per-spin maximum of f
# over the window, computed by the stage (truth_params.yaml records the value and the range).
magnetometer:
  K_Hz_per_nT: 3.49854
  f_R_Hz: 1.0e6
  f_ref_Hz: midway
  bias: { B0_nT: 9957, gamma_deg: 7.78, psi0_deg: 22.6, sigma_B0_nT: 20, sigma_gamma_deg: 0.29 }
telemetry:
  data_window_rx_s: [70, 230]
  dropouts:
    - { start_rx_s: 150, duration_spins: 1.5 }
seed: 1984
