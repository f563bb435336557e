# The 1978 Poker Flat flight as a simulation scenario (physics.md sec. 5 and 7), read by the
# simulation plugin's stages simulation.trajectory and simulation.flight.
#
# The field model is NOT part of a scenario: it is simulation.flight's `field` input, so a
# pipeline chooses the main field and adds current sheets with fieldmodels.sheet_current on
# simulation.trajectory's trajectory and fieldmodels.composite (pipelines/simulate-1978.yaml).
# Every key carries its unit; times are flight time (s since launch); unknown keys are errors.
name: poker-flat-1978-03-09-simulated
launch_utc: 1978-03-09T08:13:10Z

# Launch site (the trajectory starts here at t = 0) and telemetry station (light time),
# WGS84 geodetic.
site: { lat_deg: 65.12, lon_deg: -147.48, height_m: 200 }
station: { lat_deg: 65.12, lon_deg: -147.48, height_m: 200 }

# Height: a parabola in t through the site at t = 0 and the apogee; ground track: the WGS84
# geodesic leaving the site at azimuth_deg, paced so the payload's own horizontal speed (at
# its height) is horizontal_speed_m_per_s. Rows every row_interval_s over the data window
# widened by margin_s on each side (60-530 s here; the burn phase is not modelled).
trajectory:
  apogee_time_s: 292
  apogee_height_m: 310000          # above the ellipsoid
  azimuth_deg: 28
  horizontal_speed_m_per_s: 469
  margin_s: 10
  row_interval_s: 1

# Star-sensor attitude of 1978 (physics.md sec. 5), taken as J2000 (sec. 7). Lists are
# polynomial coefficients: RA_C_deg, DE_C_deg and rho_deg in t (deg, deg/s);
# omega_s_deg_per_s in (t - t_ref_s) (deg/s, deg/s^2, ...). CRA and SRA are at t_ref_s.
attitude:
  t_ref_s: 200
  RA_C_deg: [243.75, -1.72e-4]
  DE_C_deg: [73.30, -1.49e-4]
  rho_deg: [0.22, 0.000074]
  omega_c_deg_per_s: 44.32
  omega_s_deg_per_s: [847.97, -4.6e-4]
  CRA_ref_deg: 348.29
  SRA_ref_deg: 135.72

# Cesium sensor, reference oscillator, RLCD level and the pre-flight bias calibration.
# f_ref_Hz: every spin of 70-520 s must cross it (physics.md sec. 4.1). Computed by
# simulation.flight over this window (grid of 1/128 spin, parabolic refinement of each
# extreme) with Debian's IGRF-12 and the two sheets of pipelines/simulate-1978.yaml: the
# largest per-spin minimum of f is 173,999.8 Hz and the smallest per-spin maximum 202,516.3 Hz,
# so the level is set mid-way, 188,258 Hz: 14.3 kHz (about 4,000 nT of field) from either edge,
# so it stays crossed for any IGRF-like main field and sheets (they move f by < 1.2 kHz).
# (`f_ref_Hz: midway` makes the stage compute it; truth_params.yaml records the range.)
# Optional: bias.sigma_psi0_deg (written to flight.yaml), and magnetometer.preflight_offset
# {B0_nT, gamma_deg, psi0_deg}: flight.yaml then states bias + offset as the pre-flight
# calibration while the simulation flies `bias`. The parameters preflight_offset_B0_nT,
# preflight_offset_gamma_deg and preflight_offset_psi0_deg of simulation.trajectory and
# simulation.flight replace the offsets (set both: --set scenario.preflight_offset_B0_nT=50 ...).
magnetometer:
  K_Hz_per_nT: 3.49854
  f_R_Hz: 1.0e6
  f_ref_Hz: 188258
  bias:
    B0_nT: 9957
    gamma_deg: 7.78
    psi0_deg: 22.6
    sigma_B0_nT: 20
    sigma_gamma_deg: 0.29

# Receiver-time data window and dropouts (formats.md: windows are stated in receiver time).
# A spin is lost when its receiver-time span [t1, t3] overlaps a dropout.
telemetry:
  data_window_rx_s: [70, 520]
  dropouts:
    - { start_rx_s: 419, duration_spins: 1.5 }

# Seed of the random phases of the Larmor and reference counters (the star sensor has its own).
seed: 1978

# The slit star sensor (physics.md sec. 5, 5.1; every default of sec. 5.1 is a key here, and
# every key is required). It flies the attitude above, the magnetometer truth's. Angles in
# degrees; times are payload flight time except the pulse list's, which is on receiver time
# (t_rx = t + R/c, the light-time model of the magnetometer's time codes).
star_sensor:
  eta_deg: 45                # optical axis from the spin axis z_B
  fov_deg: 30                # along the slit (polar angles 30-60 deg)
  slit_width_deg: 0.1        # across the slit: pulse width = slit width / angular speed
  slit_tilt_deg: 0           # rotation of the slit about the optical axis
  window_s: [70, 520]        # transits simulated, and the raw stream's span (t0_s = 70)
  zero_point_A0: 1.0e-3      # pulse area A0 10^(-0.4 V), detector units x s
  seed: 19780309             # noise of the pulse list and the raw stream
  # The ground station's list (star_pulses.csv: t_rx_s, amplitude): every transit of a star
  # to limiting_magnitude, its receiver time with Gaussian jitter, its area with noise of
  # area_noise_fraction of the area plus A0 10^(-0.4 area_noise_floor_V_mag) (independent
  # Gaussians; a draw <= 0 is drawn again); false pulses (Poisson, at the area of a star at
  # the limiting magnitude) and missed transits (a random fraction) as set.
  pulse_list:
    limiting_magnitude: 5.0
    timing_jitter_s: 2.0e-5
    area_noise_fraction: 0.05
    area_noise_floor_V_mag: 5.5
    false_pulses_per_s: 0
    missed_fraction: 0
  # The raw stream (star_detector.f32, float32 at sample_rate_Hz from window_s[0]): sample i
  # is the mean over its interval of the boxcar pulses of every catalogue star to
  # faintest_V_mag, a background level wandering within background_range (smooth steps
  # between random levels at intervals drawn from background_time_scale_s), white Gaussian
  # noise of sigma white_noise, and single-sample spikes (Poisson at spike_rate_per_s,
  # amplitude uniform in spike_amplitude_range). write: false simulates the list alone, and
  # truth_stars.csv then goes to limiting_magnitude + 0.5 instead of faintest_V_mag.
  raw_stream:
    write: true
    sample_rate_Hz: 50000
    faintest_V_mag: 6.5
    white_noise: 0.05
    background_range: [0, 0.2]
    background_time_scale_s: [10, 60]
    spike_rate_per_s: 2
    spike_amplitude_range: [0.3, 3]

# field_step_s: the field model is evaluated on this grid and interpolated (cubic) in between
# (0: at every sample, slow); search_steps_per_spin: crossing search grid per spin period.
numerics:
  field_step_s: 0.02
  search_steps_per_spin: 64
