# Per-spin field magnitude and direction from a flight folder's magnetometer counts.
#   larmor run pipelines/per-spin-field.yaml                      # the example flight
#   larmor run pipelines/per-spin-field.yaml --set flight.path=/data/my-flight
larmor: 1
name: per-spin-field
stages:
  flight:
    use: telemetry.flight_folder
    with:
      path: ../tests/data/example-flight
  timing:
    use: magnetometer.light_time
    in: { spins: flight.spins, flight: flight.meta, trajectory: flight.trajectory }
  field:
    use: magnetometer.per_spin_elliptic
    with:
      drift_correction: true
    in: { spins: timing.spins, flight: flight.meta }
outputs: [timing.spins, field.per_spin]
