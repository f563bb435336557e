# Bad pipeline for the validation tests: see the .expected file.
larmor: 1
name: bad
stages:
  ? [flight, timing]
  : { use: telemetry.flight_folder }
