# elfin-zones.yaml without the mission's attitude, for build_and_run_fluxgate.sh: the fit's
# results must be the same to the last digit, so the mission's solution is no input of the fit.
larmor: 1
name: fluxgate-no-mission
stages:
  counts:
    use: fluxgate.raw_counts
  orbit:
    use: fluxgate.orbit
  model:
    use: fieldmodels.file
  field:
    use: fluxgate.orbit_field
    with: { gei: j2000 }
    in: { counts: counts.counts, orbit: orbit.orbit, model: model.model }
  zones:
    use: fluxgate.zones
    in: { counts: counts.counts }
  calibration:
    use: fluxgate.calibration
    in: { counts: counts.counts, field: field.field, zones: zones.zones }
