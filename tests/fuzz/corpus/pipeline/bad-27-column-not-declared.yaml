# An input reads a column that the connected output does not declare.
larmor: 1
stages:
  writer: { use: test.writer }
  reader:
    use: test.reader
    in: { table: writer.table, needs_count: writer.table }
