# A flight folder in the formats.md layout, reduced as the thesis did (physics.md sec. 4-4.6).
# When the folder holds a simulator's truth_spins.csv, the summary scores every result against
# it. The field model is Debian's IGRF-12 unless swapped.
#   larmor run pipelines/reduce-flight.yaml --set flight.path=/data/my-flight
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

  # --- The summary: every family's quantities, truth and scores, paired by quantity and time
  truth:  # the simulator's truth as quantities (no rows for a real flight)
    use: report.truth_quantities
    with: { times_s: "200" }
    in: { truth_spins: flight.truth_spins, times_from: [center.quantities, spin.quantities] }
  scores:  # the per-spin field and the spin fit against truth
    use: report.per_spin_scores
    in: { per_spin: per_spin.per_spin, spin_fit: spin.spin_fit, truth_spins: flight.truth_spins }
  summary:
    use: report.summary
    # no reference file: a flight that is not 1978 has no thesis column
    in: { quantities: [truth.quantities, scores.quantities, extrema.quantities, coning.quantities,
                       theta_c.quantities, center.quantities, spin.quantities] }
