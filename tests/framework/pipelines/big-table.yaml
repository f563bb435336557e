# One writer of a large table (about 2 MB of CSV), for a file size limit that it passes.
larmor: 1
name: big-table
stages:
  writer: { use: test.writer, with: { rows: 200000 } }
