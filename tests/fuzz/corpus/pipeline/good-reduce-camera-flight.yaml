# A flight folder with a star camera (formats.md's layout plus star_camera.csv, its frames and
# flight.yaml's star_camera: block; plugins/starsensor/README.md, "Star camera"), reduced: the
# camera's attitude per frame from the image files, the payload's attitude history, and the
# magnetometer's spinning phase as in reduce-flight.yaml. When the folder holds a simulator's
# truth_camera.csv (larmor simulate of a scenario with a star_camera: block), the camera is
# scored against it and the report draws its errors over time.
#   larmor simulate scenarios/poker-flat-1978-despun.yaml --out /data/despun
#   larmor run pipelines/reduce-camera-flight.yaml --set flight.path=/data/despun \
#     --print camera_scores.quantities
larmor: 1
name: reduce-camera-flight
stages:
  flight:  # the flight folder (the default is where `larmor simulate` of the 1978 scenario
           # with a despun phase writes with --out runs/simulated-despun-flight)
    use: telemetry.flight_folder
    with: { path: ../runs/simulated-despun-flight }
  stars:  # the star catalogue for the identification (Debian's BSC5 to V 6.5; path: any file)
    use: starsensor.catalogue

  # --- The star camera ---------------------------------------------------------------------
  camera:  # the frames read from their files (flight.camera_frames' folder)
    use: starsensor.camera_attitude
    in: { catalogue: stars.catalogue, frames: flight.camera_frames, flight: flight.meta,
          trajectory: flight.trajectory }
  camera_history:
    use: starsensor.camera_history
    in: { attitudes: camera.attitudes, flight: flight.meta }
  camera_scores:  # against truth_camera.csv; without it every score is undetermined
    use: starsensor.camera_scores
    in: { attitudes: camera.attitudes, truth_camera: flight.truth_camera,
          body: camera_history.body }

  # --- The magnetometer (the spinning phase) -------------------------------------------------
  timing:
    use: magnetometer.light_time
    in: { spins: flight.spins, flight: flight.meta, trajectory: flight.trajectory }
  per_spin:
    use: magnetometer.per_spin_elliptic
    in: { spins: timing.spins, flight: flight.meta }
  coning:
    use: magnetometer.coning_fit
    in: { per_spin: per_spin.per_spin }
  theta_c:
    use: magnetometer.theta_c
    in: { per_spin: per_spin.per_spin, parameters: coning.parameters }

  # --- Summary and report ------------------------------------------------------------------
  truth:  # the simulator's truth as quantities (no rows for a real flight)
    use: report.truth_quantities
    with: { times_s: "90, 200" }
    in: { truth_spins: flight.truth_spins }
  scores:
    use: report.per_spin_scores
    in: { per_spin: per_spin.per_spin, truth_spins: flight.truth_spins }
  summary:
    use: report.summary
    in: { quantities: [truth.quantities, scores.quantities, coning.quantities,
                       theta_c.quantities, camera.quantities, camera_history.quantities,
                       camera_scores.quantities] }
  report:
    use: report.html
    in:
      summary: summary.summary
      per_spin: per_spin.per_spin
      coning_residuals: coning.residuals
      coning: coning.parameters
      theta_c: theta_c.theta_c
      theta_c_fit: theta_c.fit
      truth_spins: flight.truth_spins
      camera_scores: camera_scores.scores
