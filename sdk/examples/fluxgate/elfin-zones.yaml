# ELFIN-A's fluxgate, one day: the science zones, their apparent spin from zero crossings, and
# one joint fit per zone of the calibration and the spin axis against a field model along the
# GEI orbit (README.md is the method). Built out of tree: run the installed larmor with this
# project's plugin folder, and give the data and the model with --set:
#
#   P/bin/larmor run sdk/examples/fluxgate/elfin-zones.yaml --plugin-path build-fluxgate/plugins \
#     --set counts.path=DATA/ela_fgs_20220112_raw.csv \
#     --set orbit.path=DATA/ela_state_20220112_sciencezones.csv \
#     --set attitude.path=DATA/ela_att_20220112.csv \
#     --set model.path=igrf14coeffs.txt \
#     --print calibration.zones
#
# DATA is the ELFIN folder (../shared/data/real/elfin in the Larmor tests), the model any
# coefficient file fieldmodels.file recognises (IGRF-14: ../shared/data/fieldmodels/
# igrf14coeffs.txt). The mission's attitude is read for checking only: gei.evidence (which GEI
# the files use) and calibration.zones' angle_to_mission_deg, after each fit; it is no input of
# the fit. The GEI frame is `j2000`, as gei.evidence finds (README.md, "Which GEI").
larmor: 1
name: elfin-zones
stages:
  counts:
    use: fluxgate.raw_counts
  orbit:
    use: fluxgate.orbit
  attitude:
    use: fluxgate.mission_attitude
  model:
    use: fieldmodels.file
  gei:
    use: fluxgate.gei_evidence
    in: { orbit: orbit.orbit, attitude: attitude.attitude }
  field:
    use: fluxgate.orbit_field
    with: { gei: j2000 }
    in: { counts: counts.counts, orbit: orbit.orbit, model: model.model }
  zones:
    use: fluxgate.zones
    with: { max_gap_s: 60, axis: 3 }
    in: { counts: counts.counts }
  calibration:
    use: fluxgate.calibration
    in:
      counts: counts.counts
      field: field.field
      zones: zones.zones
      mission_attitude: attitude.attitude
