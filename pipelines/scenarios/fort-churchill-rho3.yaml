# A second star-sensor flight (physics.md sec. 5.1), for checking the reductions on another
# sky and another attitude: launched from the Churchill Research Range (Manitoba) at
# 00:30 local time on 1980-02-15, spinning at 680 deg/s (1.89 rev/s) and coning at 34 deg/s
# with rho = 3 deg, with twice the 1978 sensor noise (white noise, receiver-time jitter, area
# noise) and its own star window, 90-400 s. Every key is documented in poker-flat-1978.yaml.
#
# The coning center points 48 deg above the horizon at azimuth 200 deg at t_ref_s (local
# sidereal time 148.1 deg at launch): RA 134.2 deg, DE 18.0 deg, a sky far from the 1978 one
# (RA 243.7, DE 73.3). The field's tail is about 7 deg from the zenith there (dip ~83 deg), so
# theta_c is about 42 deg and the magnetometer works as in 1978; f_ref_Hz is computed.
name: fort-churchill-1980-02-15-rho3-simulated
launch_utc: 1980-02-15T06:30:00Z
site: { lat_deg: 58.734, lon_deg: -93.820, height_m: 30 }
station: { lat_deg: 58.734, lon_deg: -93.820, height_m: 30 }

trajectory:
  apogee_time_s: 280
  apogee_height_m: 290000
  azimuth_deg: 15
  horizontal_speed_m_per_s: 450
  margin_s: 10
  row_interval_s: 1

attitude:
  t_ref_s: 200
  RA_C_deg: [134.19, 1.0e-4]
  DE_C_deg: [17.99, -2.0e-4]
  rho_deg: [3.0, 0.00005]
  omega_c_deg_per_s: 34.0
  omega_s_deg_per_s: [680.0, -3.0e-4]
  CRA_ref_deg: 120.0
  SRA_ref_deg: 40.0

magnetometer:
  K_Hz_per_nT: 3.49854
  f_R_Hz: 1.0e6
  f_ref_Hz: midway
  bias: { B0_nT: 9957, gamma_deg: 7.78, psi0_deg: 22.6, sigma_B0_nT: 20, sigma_gamma_deg: 0.29 }

telemetry:
  data_window_rx_s: [80, 420]
  dropouts:
    - { start_rx_s: 300, duration_spins: 1.0 }

seed: 1980

# Twice the 1978 noise: white noise 0.1, jitter 4e-5 s, area noise 10 % plus twice the 1978
# floor (A0 10^(-0.4 x 4.747) = 2 A0 10^(-0.4 x 5.5)).
star_sensor:
  eta_deg: 45
  fov_deg: 30
  slit_width_deg: 0.1
  slit_tilt_deg: 0
  window_s: [90, 400]
  zero_point_A0: 1.0e-3
  seed: 19800215
  pulse_list:
    limiting_magnitude: 5.0
    timing_jitter_s: 4.0e-5
    area_noise_fraction: 0.10
    area_noise_floor_V_mag: 4.747
    false_pulses_per_s: 0
    missed_fraction: 0
  raw_stream:
    write: true
    sample_rate_Hz: 50000
    faintest_V_mag: 6.5
    white_noise: 0.10
    background_range: [0, 0.2]
    background_time_scale_s: [10, 60]
    spike_rate_per_s: 2
    spike_amplitude_range: [0.3, 3]

numerics:
  field_step_s: 0.02
  search_steps_per_spin: 64
