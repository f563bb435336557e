# A flight folder in the formats.md layout, reduced as the thesis did (physics.md sec. 4-4.6):
# the magnetometer, and the star sensor (sec. 5.1) from star_detector.f32 when the folder has
# it, else from star_pulses.csv (`--set select.from=raw|list` picks). A folder without star
# data (tests/data/example-flight) runs unchanged: every star stage reports "no star data" and
# gives empty products. When the folder holds a simulator's truth_spins.csv and truth_stars.csv,
# the summary scores every result against them. The field model is Debian's IGRF-12 unless
# swapped.
#   larmor run pipelines/reduce-flight.yaml --set flight.path=/data/my-flight \
#     --print summary.summary --print summary.comparison
#   larmor run pipelines/reduce-flight.yaml --set flight.path=/data/my-flight --set select.from=list
#   larmor run pipelines/reduce-flight.yaml --set flight.path=/data/my-flight \
#     --set igrf.path=/data/igrf1975.txt      # any coefficient file: IAGA, single epoch, .COF
larmor: 1
name: reduce-flight
stages:
  igrf:  # Debian's IGRF-12 by default; --set igrf.path=FILE loads any coefficient file instead
    use: fieldmodels.file
  flight:  # the flight folder; the same id as poker-flat-1978.yaml's simulated flight
    use: telemetry.flight_folder
    with: { path: ../tests/data/example-flight }
  stars:  # the star catalogue for the identification (Debian's BSC5 to V 6.5; path: any file)
    use: starsensor.catalogue

  # --- The reduction (the same stages as poker-flat-1978.yaml) ---------------------------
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
  center:  # C at its first spin (t_ref_s), and the inertial omega_c = omega_theta + dphi_c/dt
    use: magnetometer.coning_center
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

  # --- The star sensor (physics.md sec. 5.1; the same stages as poker-flat-1978.yaml) ------
  # Both branches run on any folder (an absent file gives an empty table); select picks.
  detect:  # pulses in star_detector.f32 (none without the file)
    use: starsensor.detect_pulses
    in: { detector: flight.detector, flight: flight.meta }
  star_timing:  # star_pulses.csv, receiver time to payload time (none without the file)
    use: starsensor.light_time
    in: { pulses: flight.star_pulses, flight: flight.meta, trajectory: flight.trajectory }
  select:  # auto: the detected pulses when the raw stream gave any, else the list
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
    with: { t_ref_s: 200, times_s: "200" }
    in: { identification: identify.identification, flight: flight.meta }
  star_spin:  # Delta phi_c with the star sensor's spin phase, beside the magnetometer-only one
    use: magnetometer.star_spin_phase
    in: { per_spin: per_spin.per_spin, parameters: attitude.parameters,
          spin_phase: spin.spin_phase, model: igrf.model, trajectory: flight.trajectory,
          flight: flight.meta, truth_spins: flight.truth_spins }
  detection_scores:  # against a simulator's truth_stars.csv (no rows without it)
    use: starsensor.detection_scores
    in: { pulses: detect.pulses, truth_stars: flight.truth_stars }
  identification_scores:
    use: starsensor.identification_scores
    in: { identification: identify.identification, truth_stars: flight.truth_stars }

  # --- Field-aligned sheet currents from Delta phi_c (physics.md sec. 6), both instruments ----
  sheets_magnetometer:  # from the magnetometer-only Delta phi_c (C: the magnetometer's)
    use: currents.sheet_inversion
    in: { spin_phase: spin.spin_phase, center: center.center, model: igrf.model,
          trajectory: flight.trajectory, flight: flight.meta }
  sheets_star:  # from Delta phi_c with the star sensor's spin phase (none without star data)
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
  sheet_scores:  # against truth_params.yaml's sheets (no rows for a real flight)
    use: currents.sheet_scores
    in: { sheets: [sheets_magnetometer.sheets, sheets_star.sheets, vector_sheets.sheets],
          truth: flight.truth_sheets,
          spin_fit: spin.spin_fit, attitude: attitude.parameters, series: sheets_star.series }

  # --- The summary: every family's quantities, truth and scores, paired by quantity and time;
  # and the comparison of the two instruments (summary.comparison)
  truth:  # the simulator's truth as quantities (no rows for a real flight)
    use: report.truth_quantities
    with: { times_s: "200" }
    in: { truth_spins: flight.truth_spins,
          times_from: [center.quantities, spin.quantities, attitude.quantities] }
  scores:  # the per-spin field and the spin fit against truth
    use: report.per_spin_scores
    in: { per_spin: per_spin.per_spin, spin_fit: spin.spin_fit, truth_spins: flight.truth_spins }
  summary:
    use: report.summary
    # no reference file: a flight that is not 1978 has no thesis column
    in: { quantities: [truth.quantities, scores.quantities, extrema.quantities, coning.quantities,
                       theta_c.quantities, center.quantities, spin.quantities,
                       detect.quantities, identify.quantities, attitude.quantities,
                       star_spin.quantities, detection_scores.quantities,
                       identification_scores.quantities, sheets_magnetometer.quantities,
                       sheets_star.quantities, vector.quantities, vector_sheets.quantities,
                       sheet_scores.quantities] }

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
      models: [igrf.model]
      trajectory: flight.trajectory
      flight: flight.meta
      approximation: approximation.errors
      truth_spins: flight.truth_spins
      truth_sheets: flight.truth_sheets
      detection_bins: detection_scores.bins
      sheets: [sheets_magnetometer.sheets, sheets_star.sheets, vector_sheets.sheets]

# What the run folder gets: every product but the raw stream (flight.detector, a short YAML
# anyway), the truth per transit (flight.truth_stars, 1.8 M rows for a simulated 1978 flight),
# the catalogue and the per-pulse tables on the way to the identification (flight.star_pulses,
# star_timing.pulses, detect.pulses, select.pulses: identify.identification has every pulse).
# Add any of them here to keep it.
outputs:
  - igrf.model
  - flight.meta
  - flight.trajectory
  - flight.spins
  - flight.truth_spins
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
  - detection_scores.bins
  - detection_scores.quantities
  - identification_scores.quantities
  - truth.quantities
  - scores.quantities
  - summary.summary
  - summary.comparison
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
  - report.page
