# Swarm-A's field along one polar pass: the residual from a field model in the geocentric
# North-East-Centre frame, and the field-aligned currents by the single-satellite method
# (plugins/currents/README.md, "Single-satellite FAC").
#   larmor run pipelines/swarm-fac.yaml --print fac.crossings
#   larmor run pipelines/swarm-fac.yaml --set swarm.path=/data/SW_MAGA_LR_1B_vires.csv \
#     --set igrf.path=/data/igrf14coeffs.txt --print residual.bands --print fac.crossings
# swarm.path: a VirES CSV of a Swarm magnetic product (Timestamp, Latitude, Longitude, Radius,
# F, B_NEC as {N;E;C}); igrf.path: any coefficient file fieldmodels.file recognises. The
# defaults are the copies beside the repository in ../shared/data (the 2016-01-01 Swarm-A pass,
# 00:28-01:00 UT, and IGRF-14); elsewhere give your own.
larmor: 1
name: swarm-fac
stages:
  swarm:
    use: telemetry.swarm_csv
    with: { path: ../../shared/data/real/swarm/swarmA_MAG_LR_1B_20160101T0028_0100_10s.csv }
  igrf:
    use: fieldmodels.file
    with: { path: ../../shared/data/fieldmodels/igrf14coeffs.txt }
  residual:
    use: fieldmodels.satellite_residual
    in: { track: swarm.track, model: igrf.model }
  fac:
    use: currents.single_satellite_fac
    in: { residuals: residual.residuals }
outputs: [residual.residuals, residual.bands, fac.fac, fac.crossings]
