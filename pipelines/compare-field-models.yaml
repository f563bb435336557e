# Field models side by side along a flight, in the form of the thesis's Table 3-1 (F, D, I and
# the dip rate at given flight times), with each model's differences from the first.
#   larmor run pipelines/compare-field-models.yaml
#   larmor run pipelines/compare-field-models.yaml --set flight.path=/data/my-flight
#   larmor run pipelines/compare-field-models.yaml --set igrf1975.path=/data/my-coefficients.txt
#
# The example flight's trajectory covers 95-165 s only (its telemetry window is 100-160 s), so
# the 1978 sheets are cut to it: the downward sheet of 95-170 s ends at 165 s here, and the
# upward sheet of 170-220 s lies wholly beyond the trajectory (a sheet's window must lie inside
# it). On a full flight set sheet_down.t_exit_s=170 and un-comment sheet_up below.
larmor: 1
name: compare-field-models
stages:
  flight:
    use: telemetry.flight_folder
    with:
      path: ../tests/data/example-flight
  # Debian's IGRF-12 (casacore-data-igrf): the default IGRF, first in the list, so every
  # difference is from it.
  igrf:
    use: fieldmodels.igrf
  # IGRF 1975 (IGRF-2, degree 8 with secular variation), the thesis's model. The file is the
  # project's copy; give your own coefficients' path.
  igrf1975:
    use: fieldmodels.single_epoch_table
    with:
      path: ../../shared/data/fieldmodels/igrf1975_IGRF2_epoch1975_n8.txt
  # The IGRF 1975 dipole (its g10, g11, h11 are the stage's defaults): how much of the field
  # along the flight is the dipole.
  dipole:
    use: fieldmodels.dipole
  # The 1978 field-aligned sheets (physics.md sec. 6) on IGRF 1975, so their effect on D and I
  # shows in the differences.
  sheet_down:
    use: fieldmodels.sheet_current
    with:
      t_enter_s: 95
      t_exit_s: 165      # 170 s in 1978; the example trajectory ends at 165 s
      J_A_per_m2: -5e-6  # downward, into the ionosphere
    in: { main: igrf1975.model, trajectory: flight.trajectory, flight: flight.meta }
  # sheet_up:
  #   use: fieldmodels.sheet_current
  #   with:
  #     t_enter_s: 170
  #     t_exit_s: 220
  #     J_A_per_m2: 4e-6   # upward, out of the ionosphere
  #   in: { main: igrf1975.model, trajectory: flight.trajectory, flight: flight.meta }
  with_sheets:
    use: fieldmodels.composite
    in:
      main: igrf1975.model
      perturbations: [sheet_down.perturbation]  # on a full flight: add sheet_up.perturbation
  compare:
    use: fieldmodels.compare
    with:
      step_s: 5
    in:
      models: [igrf.model, igrf1975.model, dipole.model, with_sheets.model]
      trajectory: flight.trajectory
      flight: flight.meta
outputs: [compare.comparison, compare.differences]
