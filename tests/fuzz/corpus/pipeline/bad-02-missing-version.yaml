# Bad pipeline for the validation tests: see the .expected file.
name: bad
stages:
  flight:
    use: telemetry.flight_folder
    with: { path: ../../data/example-flight }
