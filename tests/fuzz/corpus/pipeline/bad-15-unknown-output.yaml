# Bad pipeline for the validation tests: see the .expected file.
larmor: 1
name: bad
stages:
  flight:
    use: telemetry.flight_folder
    with: { path: ../../data/example-flight }
  timing:
    use: magnetometer.light_time
    in: { spins: flight.spin, flight: flight.meta, trajectory: flight.trajectory }
