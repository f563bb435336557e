# An input requires a column that the connected output declares only as optional.
larmor: 1
stages:
  writer: { use: test.writer }
  reader:
    use: test.reader
    in: { table: writer.table, needs_length: writer.table }
