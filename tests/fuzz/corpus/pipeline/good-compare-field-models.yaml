# Field models side by side along the 1978 flight, in the form of the thesis's Table 3-1:
# F, D, I and the dip-angle rate at 90 s and 490 s, with each model's differences from the
# first (Debian's IGRF-12). The trajectory is the built-in 1978 flight's
# (pipelines/scenarios/poker-flat-1978.yaml).
#   larmor run pipelines/compare-field-models.yaml --print compare.comparison
#   larmor run pipelines/compare-field-models.yaml --set igrf1975.path=/data/igrf1975.txt \
#     --set igrf14.path=/data/igrf14coeffs.txt
# IGRF 1975 and IGRF-14 are tables given as paths: the defaults below are the copies beside the
# repository in ../shared/data (a user's machine gives its own); IGRF-12 comes from Debian.
larmor: 1
name: compare-field-models
stages:
  flight:
    use: simulation.trajectory
    with: { scenario: scenarios/poker-flat-1978.yaml }
  igrf:
    use: fieldmodels.igrf
  # IGRF 1975 (IGRF-2, degree 8 with secular variation): the model of the thesis.
  igrf1975:
    use: fieldmodels.single_epoch_table
    with: { path: ../../shared/data/fieldmodels/igrf1975_IGRF2_epoch1975_n8.txt }
  # IGRF-14: its 1975 and 1980 models are definitive (DGRF).
  igrf14:
    use: fieldmodels.iaga_table
    with: { path: ../../shared/data/fieldmodels/igrf14coeffs.txt }
  # The 1978 field-aligned sheets (physics.md sec. 6, 7) on IGRF-12, so their effect on D and
  # I shows beside the differences between models.
  sheet_down:
    use: fieldmodels.sheet_current
    with: { t_enter_s: 95, t_exit_s: 170, J_A_per_m2: -5e-6 }  # into the ionosphere
    in: { main: igrf.model, trajectory: flight.trajectory, flight: flight.meta }
  sheet_up:
    use: fieldmodels.sheet_current
    with: { t_enter_s: 170, t_exit_s: 220, J_A_per_m2: 4e-6 }  # out of it
    in: { main: igrf.model, trajectory: flight.trajectory, flight: flight.meta }
  with_sheets:
    use: fieldmodels.composite
    in: { main: igrf.model, perturbations: [sheet_down.perturbation, sheet_up.perturbation] }
  compare:
    use: fieldmodels.compare
    with: { t_begin_s: 90, t_end_s: 490, step_s: 400 }
    in:
      models: [igrf.model, igrf1975.model, igrf14.model, with_sheets.model]
      trajectory: flight.trajectory
      flight: flight.meta
outputs: [compare.comparison, compare.differences]
