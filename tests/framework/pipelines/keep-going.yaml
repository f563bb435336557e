# One stage fails (`broken`); `after_broken` reads it. `good` and `after_good` do not need it:
# with --keep-going they run and their products are written; without, nothing is written.
larmor: 1
name: keep-going
stages:
  good: { use: test.writer }
  after_good: { use: test.reader, in: { table: good.table } }
  broken: { use: test.writer, with: { fail: true } }
  after_broken: { use: test.reader, in: { table: broken.table } }
