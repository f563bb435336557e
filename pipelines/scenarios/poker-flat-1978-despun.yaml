# The 1978 Poker Flat flight with a despun phase and a star camera (issue 11), read by the
# simulation plugin's stages simulation.trajectory and simulation.flight: the spinning, coning
# flight of poker-flat-1978.yaml until star_camera.despin_t_s, then a despun payload turning at
# small residual rates while a star camera takes frames (plugins/starsensor/README.md, "Star
# camera: the despun phase and the attitude history"). The magnetometer's data window ends at
# the despin (its spin counts need the spin); the slit star sensor is left out (it needs the
# spin too, and its 50 kHz stream would dominate the run).
#
# The field model is NOT part of a scenario: it is simulation.flight's `field` input, so a
# pipeline chooses the main field and adds current sheets with fieldmodels.sheet_current on
# simulation.trajectory's trajectory and fieldmodels.composite (pipelines/star-camera-1978.yaml).
# Every key carries its unit; times are flight time (s since launch); unknown keys are errors.
name: poker-flat-1978-03-09-despun-simulated
launch_utc: 1978-03-09T08:13:10Z

# Launch site (the trajectory starts here at t = 0) and telemetry station (light time),
# WGS84 geodetic.
site: { lat_deg: 65.12, lon_deg: -147.48, height_m: 200 }
station: { lat_deg: 65.12, lon_deg: -147.48, height_m: 200 }

# Height: a parabola in t through the site at t = 0 and the apogee; ground track: the WGS84
# geodesic leaving the site at azimuth_deg, paced so the payload's own horizontal speed (at
# its height) is horizontal_speed_m_per_s. Rows every row_interval_s over the data window
# widened by margin_s on each side (60-435 s here; the burn phase is not modelled).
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
  data_window_rx_s: [70, 400]      # ends at the despin
  dropouts:
    - { start_rx_s: 350, duration_spins: 1.5 }

# Seed of the random phases of the Larmor and reference counters (the camera has its own).
seed: 1978

# The despun phase and its star camera. At despin_t_s the payload is despun at once (a yo-yo
# despin takes a fraction of a second; no frame is taken during it) and from then on turns at
# the residual body rate omega_B(t) = residual_rate + rate_drift (t - despin_t_s), in body
# components: R_IB(t) = R_IB(despin) Exp(omega_B (t - despin)) for a constant rate, integrated
# on a 1 ms grid with a drift. The camera looks along q_body_from_camera (v_B = q v_C, [w, x,
# y, z]; camera frame: +z_C the boresight, +x_C along the pixel columns, +y_C along the rows):
# here 20 deg from z_B, turned about x_B. Frames at frame_rate_Hz over frames_s (mid-exposure,
# payload time), each smeared by the body rate over exposure_s. flight.yaml states fov_deg
# exactly, or with stated_fov_range_deg: [low, high] only that range (a lens not known).
# image: the frame simulator's sensor and sky (plugins/starsensor/camera/frame_simulator.hpp;
# a key left out keeps its default there): faintest_V_mag, psf_sigma_px, electrons_per_s_at_V0,
# background_e_per_s, read_noise_e, gain_e_per_DN, bias_DN, bits (8 or 16), hot_pixels,
# false_stars (glints, debris, from false_star_brightest_V to faintest_V_mag), smear.
star_camera:
  despin_t_s: 400
  residual_rate_deg_per_s: [0.18, -0.27, 0.12]   # 0.346 deg/s at the despin
  rate_drift_deg_per_s2: [0.002, 0.001, -0.0015] # turns the rate vector by 11 deg in 25 s
  frames_s: [401, 424.9]                         # 240 frames
  frame_rate_Hz: 10
  exposure_s: 0.05
  q_body_from_camera: [0.984807753012208, 0.173648177666930, 0, 0]
  width_px: 1024
  height_px: 768
  fov_deg: 12
  seed: 19780310
  image:
    faintest_V_mag: 6.5
    hot_pixels: 20
    false_stars: 5
    false_star_brightest_V: 3
    smear: true

# field_step_s: the field model is evaluated on this grid and interpolated (cubic) in between
# (0: at every sample, slow); search_steps_per_spin: crossing search grid per spin period.
numerics:
  field_step_s: 0.02
  search_steps_per_spin: 64
