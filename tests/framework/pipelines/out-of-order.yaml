# per-spin-field.yaml with its stages listed in reverse dependency order: the host must still
# run flight, then timing, then field.
larmor: 1
name: out-of-order
stages:
  field:
    use: magnetometer.per_spin_elliptic
    in: { spins: timing.spins, flight: flight.meta }
  timing:
    use: magnetometer.light_time
    in: { spins: flight.spins, flight: flight.meta, trajectory: flight.trajectory }
  flight:
    use: telemetry.flight_folder
    with: { path: ../../data/example-flight }
