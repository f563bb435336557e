# The per-spin inversion reads spins after light time; the raw spins of the flight folder
# (receiver time, no t1_s) are another kind, so skipping magnetometer.light_time fails here.
larmor: 1
stages:
  flight:
    use: telemetry.flight_folder
    with: { path: /nonexistent }
  field:
    use: magnetometer.per_spin_elliptic
    in: { spins: flight.spins, flight: flight.meta }
