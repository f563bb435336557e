# An input reads a column in another unit than the connected output writes it.
larmor: 1
stages:
  writer: { use: test.writer }
  reader:
    use: test.reader
    in: { table: writer.table, needs_ms: writer.table }
