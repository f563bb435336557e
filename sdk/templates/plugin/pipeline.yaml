# Reads a flight folder and converts its trajectory heights from metres to kilometres with the
# template plugin's stage. The flight folder is given on the command line, since this folder
# may be copied anywhere:
#   larmor run pipeline.yaml --plugin-path build/plugins \
#       --set flight.path=/path/to/larmor/tests/data/example-flight
larmor: 1
name: template-scale-height
stages:
  flight:
    use: telemetry.flight_folder  # path: set with --set flight.path=FOLDER
  scale:
    use: template.scale_column
    with: { column: height_m, factor: 0.001 }
    in: { table: flight.trajectory }
outputs: [scale.scaled]
