# A small pipeline of the fluxgate plugin for build_and_run_fluxgate.sh's bad-input checks: the
# raw-counts reader and the zones, on a file the script writes with bad rows in it.
larmor: 1
name: fluxgate-bad-input
stages:
  counts:
    use: fluxgate.raw_counts
  zones:
    use: fluxgate.zones
    in: { counts: counts.counts }
