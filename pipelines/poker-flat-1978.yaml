# The 1978 Poker Flat flight end to end (the README's main job): simulate the flight with the
# star sensor's attitude as truth (pipelines/scenarios/poker-flat-1978.yaml, Debian's IGRF-12
# and the two field-aligned sheets of physics.md sec. 7), then reduce both instruments from the
# simulated raw data: the magnetometer telemetry as the thesis did (physics.md sec. 4-4.6), and
# the star sensor from its raw detector stream (sec. 5.1: detection, lost-in-space
# identification, attitude). Score every result against truth and against the thesis, and
# compare the two instruments (thesis ch. 3.3), with Delta phi_c from the star sensor's spin
# phase beside the magnetometer-only one (sec. 4.5); find the field-aligned sheet currents from
# both Delta phi_c and, with the star attitude, from the magnetometer as a vector instrument, with
# the in-flight bias calibration (sec. 6; plugins/currents/README.md).
#   larmor run pipelines/poker-flat-1978.yaml --print summary.summary --print summary.comparison
#   larmor run pipelines/poker-flat-1978.yaml --set select.from=list   # star sensor from the list
#   larmor run pipelines/poker-flat-1978.yaml --set igrf.path=/data/igrf1975.txt  # IGRF 1975
larmor: 1
name: poker-flat-1978
stages:
  # The main field: one stage, swapped with --set igrf.use=... (the simulation and the
  # reduction share it; the reduction does not know the sheets).
  igrf:  # Debian's IGRF-12 by default; --set igrf.path=FILE loads any coefficient file instead
    use: fieldmodels.file

  # --- The simulated flight -------------------------------------------------------------
  scenario:
    use: simulation.trajectory
    with: { scenario: scenarios/poker-flat-1978.yaml }
  sheet_down:  # 95-170 s, about 5e-6 A/m^2 into the ionosphere
    use: fieldmodels.sheet_current
    with: { t_enter_s: 95, t_exit_s: 170, J_A_per_m2: -5e-6 }
    in: { main: igrf.model, trajectory: scenario.trajectory, flight: scenario.meta }
  sheet_up:  # 170-220 s, about 4e-6 A/m^2 out of it
    use: fieldmodels.sheet_current
    with: { t_enter_s: 170, t_exit_s: 220, J_A_per_m2: 4e-6 }
    in: { main: igrf.model, trajectory: scenario.trajectory, flight: scenario.meta }
  field:
    use: fieldmodels.composite
    in: { main: igrf.model, perturbations: [sheet_down.perturbation, sheet_up.perturbation] }
  stars:  # BSC5 (Debian's xplanet) to V 6.5, the stars the simulated sensor sees
    use: starsensor.catalogue
  flight:
    use: simulation.flight
    with: { scenario: scenarios/poker-flat-1978.yaml }
    in: { field: field.model, trajectory: scenario.trajectory, flight: scenario.meta,
          catalogue: stars.catalogue }

  # --- The reduction (the same stages as reduce-flight.yaml) ------------------------------
  timing:
    use: magnetometer.light_time
    in: { spins: flight.spins, flight: flight.meta, trajectory: flight.trajectory }
  per_spin:
    use: magnetometer.per_spin_elliptic
    in: { spins: timing.spins, flight: flight.meta }
  extrema:  # the thesis's extremum-polynomial method, for comparison
    use: magnetometer.coning_extrema
    in: { per_spin: per_spin.per_spin }
  coning:
    use: magnetometer.coning_fit
    in: { per_spin: per_spin.per_spin }
  theta_c:
    use: magnetometer.theta_c
    in: { per_spin: per_spin.per_spin, parameters: coning.parameters }
  center:  # C from theta_c and the model; also the inertial omega_c = omega_theta + dphi_c/dt
    use: magnetometer.coning_center
    with: { t_ref_s: 90 }  # the time the thesis gives C for (physics.md sec. 4.6)
    in: { theta_c: theta_c.theta_c, fit: theta_c.fit, coning: coning.parameters,
          model: igrf.model, trajectory: flight.trajectory, flight: flight.meta }
  spin:
    use: magnetometer.spin_phase
    in: { per_spin: per_spin.per_spin, coning: coning.parameters, center: center.center,
          model: igrf.model, trajectory: flight.trajectory, flight: flight.meta }
  approximation:  # the flight's own bias, field, coning and spin
    use: magnetometer.approximation_error
    in: { flight: flight.meta, per_spin: per_spin.per_spin, coning: coning.parameters,
          center: center.center, spin_fit: spin.spin_fit }
  bias:
    use: magnetometer.bias_sensitivity
    in: { flight: flight.meta, per_spin: per_spin.per_spin, coning: coning.parameters,
          center: center.center, spin_fit: spin.spin_fit }

  # --- The star sensor (physics.md sec. 5.1; the same stages as reduce-flight.yaml) ---------
  detect:  # pulses in the raw detector stream
    use: starsensor.detect_pulses
    in: { detector: flight.detector, flight: flight.meta }
  star_timing:  # the ground station's pulse list, receiver time to payload time
    use: starsensor.light_time
    in: { pulses: flight.star_pulses, flight: flight.meta, trajectory: flight.trajectory }
  select:  # auto: the detected pulses (the raw stream has some); --set select.from=list
    use: starsensor.select_pulses
    in: { detected: detect.pulses, listed: star_timing.pulses }
  identify:  # lost in space by default
    use: starsensor.identify
    in:
      pulses: select.pulses
      catalogue: stars.catalogue
      flight: flight.meta
      # With the magnetometer's coning center and theta as a prior instead (a smaller search):
      # center: center.center
      # coning: coning.parameters
  attitude:  # batch fit with covariance, and the time history
    use: starsensor.attitude
    with: { t_ref_s: 200, times_s: "90, 200" }  # the thesis's times (physics.md sec. 4.6, 5)
    in: { identification: identify.identification, flight: flight.meta }
  star_spin:  # Delta phi_c with the star sensor's spin phase, beside the magnetometer-only one
    use: magnetometer.star_spin_phase
    in: { per_spin: per_spin.per_spin, parameters: attitude.parameters,
          spin_phase: spin.spin_phase, model: igrf.model, trajectory: flight.trajectory,
          flight: flight.meta, truth_spins: flight.truth_spins }
  # --- Field-aligned sheet currents (physics.md sec. 4.5, 6; plugins/currents/README.md) ------
  sheets_magnetometer:  # from the magnetometer-only Delta phi_c (C: the magnetometer's)
    use: currents.sheet_inversion
    in: { spin_phase: spin.spin_phase, center: center.center, model: igrf.model,
          trajectory: flight.trajectory, flight: flight.meta }
  sheets_star:  # from Delta phi_c with the star sensor's spin phase (C: the star sensor's)
    use: currents.sheet_inversion
    in: { star_spin_phase: star_spin.star_spin_phase, attitude: attitude.parameters,
          model: igrf.model, trajectory: flight.trajectory, flight: flight.meta }
  vector:  # the magnetometer as a vector instrument: per spin the field in I and NED, the residual
    use: currents.vector_field
    in: { per_spin: per_spin.per_spin, star_spin_phase: star_spin.star_spin_phase,
          parameters: attitude.parameters, model: igrf.model, trajectory: flight.trajectory,
          flight: flight.meta }
  vector_sheets:  # sheets (entry, exit, J, orientation) and the bias B0, gamma, psi0: one Ceres fit
    use: currents.vector_sheets
    in: { vector_field: vector.vector_field, initial_sheets: sheets_star.sheets,
          parameters: attitude.parameters, model: igrf.model, trajectory: flight.trajectory,
          flight: flight.meta, truth_sheets: flight.truth_sheets, truth_spins: flight.truth_spins }
  sheet_scores:  # every source against the true sheets; the omega_s the magnetometer's fit absorbs
    use: currents.sheet_scores
    in: { sheets: [sheets_magnetometer.sheets, sheets_star.sheets, vector_sheets.sheets],
          truth: flight.truth_sheets, spin_fit: spin.spin_fit, attitude: attitude.parameters,
          series: sheets_star.series }
  detection_scores:  # the raw-stream detection against the simulated transits
    use: starsensor.detection_scores
    in: { pulses: detect.pulses, truth_stars: flight.truth_stars }
  identification_scores:
    use: starsensor.identification_scores
    in: { identification: identify.identification, truth_stars: flight.truth_stars }

  # --- The summary: every family's quantities, truth and scores, paired by quantity and time;
  # and the comparison of the two instruments (summary.comparison)
  truth:  # the simulator's truth as quantities (no rows for a real flight)
    use: report.truth_quantities
    with: { times_s: "90, 200" }
    in: { truth_spins: flight.truth_spins,
          times_from: [center.quantities, spin.quantities, attitude.quantities] }
  scores:  # the per-spin field and the spin fit against truth
    use: report.per_spin_scores
    in: { per_spin: per_spin.per_spin, spin_fit: spin.spin_fit, truth_spins: flight.truth_spins }
  summary:
    use: report.summary
    with:  # the thesis's magnetometer-only and star-sensor values, each at its own time
      references: references/thesis-1978.yaml
    in: { quantities: [truth.quantities, scores.quantities, extrema.quantities, coning.quantities,
                       theta_c.quantities, center.quantities, spin.quantities,
                       detect.quantities, identify.quantities, attitude.quantities,
                       star_spin.quantities, detection_scores.quantities,
                       identification_scores.quantities, vector.quantities,
                       vector_sheets.quantities, sheet_scores.quantities] }

  # --- The report: one self-contained page, report.html in the run folder, and each figure
  # as report.ID.svg and report.ID.pdf (every input optional; what is missing is listed)
  report:
    use: report.html
    in:
      summary: summary.summary
      comparison: summary.comparison
      per_spin: per_spin.per_spin
      coning_residuals: coning.residuals
      coning: coning.parameters
      theta_c: theta_c.theta_c
      theta_c_fit: theta_c.fit
      spin_phase: spin.spin_phase
      spin_fit: spin.spin_fit
      star_spin_phase: star_spin.star_spin_phase
      star_parameters: attitude.parameters
      transits: attitude.transits
      models: [igrf.model, field.model]  # the reduction's model and the simulated field
      trajectory: flight.trajectory
      flight: flight.meta
      approximation: approximation.errors
      truth_spins: flight.truth_spins
      truth_sheets: flight.truth_sheets
      detection_bins: detection_scores.bins
      sheets: [sheets_magnetometer.sheets, sheets_star.sheets, vector_sheets.sheets]

# What the run folder gets: every product but the raw stream (flight.detector, written only as
# a short YAML anyway), the 1.8 M-row truth per transit (flight.truth_stars), the catalogue (a
# copy of its file) and the per-pulse tables on the way to the identification (flight.star_pulses,
# star_timing.pulses, detect.pulses, select.pulses: identify.identification has every pulse).
# Add any of them here to keep it.
outputs:
  - igrf.model
  - scenario.meta
  - scenario.trajectory
  - sheet_down.perturbation
  - sheet_up.perturbation
  - field.model
  - flight.meta
  - flight.trajectory
  - flight.spins
  - flight.truth_spins
  - flight.quantities
  - timing.spins
  - per_spin.per_spin
  - extrema.parameters
  - extrema.residuals
  - extrema.quantities
  - extrema.extrema
  - coning.parameters
  - coning.residuals
  - coning.quantities
  - coning.windows
  - theta_c.theta_c
  - theta_c.fit
  - theta_c.quantities
  - center.center
  - center.quantities
  - spin.spin_phase
  - spin.spin_fit
  - spin.rotation_angles
  - spin.quantities
  - approximation.errors
  - approximation.summary
  - bias.sensitivity
  - bias.recovered_bias
  - detect.quantities
  - identify.identification
  - identify.quantities
  - attitude.parameters
  - attitude.history
  - attitude.transits
  - attitude.quantities
  - star_spin.star_spin_phase
  - star_spin.quantities
  - flight.truth_sheets
  - sheets_magnetometer.sheets
  - sheets_magnetometer.series
  - sheets_magnetometer.quantities
  - sheets_star.sheets
  - sheets_star.series
  - sheets_star.quantities
  - vector.vector_field
  - vector.quantities
  - vector_sheets.sheets
  - vector_sheets.calibration
  - vector_sheets.residuals
  - vector_sheets.quantities
  - sheet_scores.scores
  - sheet_scores.spin_absorption
  - sheet_scores.quantities
  - detection_scores.bins
  - detection_scores.quantities
  - identification_scores.quantities
  - truth.quantities
  - scores.quantities
  - summary.summary
  - summary.comparison
  - report.page
