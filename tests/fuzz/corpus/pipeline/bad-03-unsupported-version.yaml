# Bad pipeline for the validation tests: see the .expected file.
larmor: 2
name: bad
stages:
  flight:
    use: telemetry.flight_folder
    with: { path: ../../data/example-flight }
