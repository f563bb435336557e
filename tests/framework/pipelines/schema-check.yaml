# A writer that can break its output's schema after run(): the host must name the stage.
larmor: 1
name: schema-check
stages:
  writer: { use: test.writer }
