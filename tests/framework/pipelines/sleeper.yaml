# A stage that finishes at once (`good`), one that runs for `sleep.seconds` (checking the
# host's stop request unless sleep.cooperates=false), and one that reads what it writes: for
# the per-stage time limit and for a run killed while a stage runs.
larmor: 1
name: sleeper
stages:
  good: { use: test.writer }
  sleep: { use: test.sleeper, with: { seconds: 30 } }
  after_sleep: { use: test.reader, in: { table: sleep.table } }
