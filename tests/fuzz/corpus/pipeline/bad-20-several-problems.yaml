# Bad pipeline for the validation tests: see the .expected file.
larmor: 1
name: bad
stages:
  flight:
    use: telemetry.flight_folder
    with: { outlier_window_spins: 2.5 }
  timing:
    use: magnetometer.light_time
    in: { spins: flight.spins, flight: flight.meta, trajectory: flight.trajectory }
  field:
    use: magnetometer.per_spin_elliptic
    with: { drift_correction: maybe }
    in: { spins: timing.spins }
