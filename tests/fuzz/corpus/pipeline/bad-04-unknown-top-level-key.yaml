# Bad pipeline for the validation tests: see the .expected file.
larmor: 1
name: bad
stagse:
  flight:
    use: telemetry.flight_folder
    with: { path: ../../data/example-flight }
