# The simulated 1978 flight (physics.md sec. 5-7): Debian's IGRF-12, the scenario's trajectory,
# the two field-aligned sheets of sec. 7 on that trajectory, and the forward model with exact
# RLCD counts, light time and the dropout at 419 s. Writes a complete flight folder (with
# truth_spins.csv and truth_params.yaml) that telemetry.flight_folder reads, and outputs its
# products (all but the star sensor's largest, listed below), so the reduction pipelines can run
# on `sim.spins` directly or on the folder.
#   larmor run pipelines/simulate-1978.yaml
#   larmor run pipelines/simulate-1978.yaml --set sim.output_folder=/data/sim-1978
#   larmor run pipelines/simulate-1978.yaml --set igrf.use=fieldmodels.single_epoch_table \
#     --set igrf.path=../shared/data/fieldmodels/igrf1975_IGRF2_epoch1975_n8.txt
larmor: 1
name: simulate-1978
stages:
  igrf:
    use: fieldmodels.igrf
  flight:
    use: simulation.trajectory
    with: { scenario: scenarios/poker-flat-1978.yaml }
  # 95-170 s: about 5e-6 A/m^2 into the ionosphere (downward, so negative).
  sheet_down:
    use: fieldmodels.sheet_current
    with: { t_enter_s: 95, t_exit_s: 170, J_A_per_m2: -5e-6 }
    in: { main: igrf.model, trajectory: flight.trajectory, flight: flight.meta }
  # 170-220 s: about 4e-6 A/m^2 out of the ionosphere (upward).
  sheet_up:
    use: fieldmodels.sheet_current
    with: { t_enter_s: 170, t_exit_s: 220, J_A_per_m2: 4e-6 }
    in: { main: igrf.model, trajectory: flight.trajectory, flight: flight.meta }
  field:
    use: fieldmodels.composite
    in:
      main: igrf.model
      perturbations: [sheet_down.perturbation, sheet_up.perturbation]
  stars:  # BSC5 (Debian's xplanet) to V 6.5, the stars the simulated sensor sees
    use: starsensor.catalogue
  sim:
    use: simulation.flight
    with:
      scenario: scenarios/poker-flat-1978.yaml
      output_folder: ../runs/simulated-1978-flight
    in: { field: field.model, trajectory: flight.trajectory, flight: flight.meta,
          catalogue: stars.catalogue }

# What the run folder gets: every product but the star sensor's raw stream and its truth per
# transit (1.8 M rows), which the flight folder (output_folder) holds as star_detector.f32 and
# truth_stars.csv.
outputs:
  - igrf.model
  - flight.meta
  - flight.trajectory
  - sheet_down.perturbation
  - sheet_up.perturbation
  - field.model
  - sim.meta
  - sim.trajectory
  - sim.spins
  - sim.truth_spins
  - sim.quantities
  - sim.star_pulses
