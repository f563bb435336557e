# The 1978 Poker Flat flight without coning (rho = 0, everything else as in
# poker-flat-1978.yaml): the case a reduction must get through with rho reported as an upper
# limit and the coning rate undetermined (issue 8 sec. 5).
#   larmor simulate pipelines/scenarios/no-coning.yaml --out DIR
#   larmor run pipelines/reduce-flight.yaml --set flight.path=DIR
#
# The field model is NOT part of a scenario: it is simulation.flight's `field` input, so a
# pipeline chooses the main field and adds current sheets with fieldmodels.sheet_current on
# simulation.trajectory's trajectory and fieldmodels.composite (pipelines/simulate-1978.yaml).
# Every key carries its unit; times are flight time (s since launch); unknown keys are errors.
name: no-coning-simulated
launch_utc: 1978-13-45T99:00:00Z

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
  rho_deg: [0, 0]                  # no coning: the spin axis stays on C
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

# Seed of the random phases of the Larmor and reference counters.
seed: 1978

# field_step_s: the field model is evaluated on this grid and interpolated (cubic) in between
# (0: at every sample, slow); search_steps_per_spin: crossing search grid per spin period.
numerics:
  field_step_s: 0.02
  search_steps_per_spin: 64
