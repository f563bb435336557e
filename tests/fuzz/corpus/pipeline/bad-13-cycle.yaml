# Bad pipeline for the validation tests: see the .expected file.
larmor: 1
name: bad
stages:
  flight:
    use: telemetry.flight_folder
    with: { path: ../../data/example-flight }
  a:
    use: magnetometer.light_time
    in: { spins: b.spins, flight: flight.meta, trajectory: flight.trajectory }
  b:
    use: magnetometer.light_time
    in: { spins: a.spins, flight: flight.meta, trajectory: flight.trajectory }
