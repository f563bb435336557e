# The 1978 Poker Flat flight with a despun phase and a star camera (issue 11): the spinning,
# coning flight until 400 s (pipelines/scenarios/poker-flat-1978-despun.yaml, Debian's IGRF-12
# and the two field-aligned sheets of physics.md sec. 7), then a despun payload turning at
# residual rates of about 0.35 deg/s while a star camera takes 240 frames (10 per second, 50 ms
# exposures, 12 deg across 1024x768 px). Reduced: the camera's attitude per frame (extraction,
# lost-in-space identification against BSC5, then tracking), the payload's attitude history
# (the body attitude per frame with its rates, and the slit sensor's history table), the scores
# against the simulator's truth, the magnetometer's spinning phase as in the main job, and the
# report with the camera's errors against truth over time (plugins/starsensor/README.md, "Star
# camera: the despun phase and the attitude history").
#   larmor run pipelines/star-camera-1978.yaml --print camera_scores.quantities
#   larmor simulate scenarios/poker-flat-1978-despun.yaml --out /data/despun   # the folder, and
#   larmor run pipelines/reduce-camera-flight.yaml --set flight.path=/data/despun   # its reduction
larmor: 1
name: star-camera-1978
stages:
  igrf:  # Debian's IGRF-12 by default; --set igrf.path=FILE loads any coefficient file instead
    use: fieldmodels.file

  # --- The simulated flight -------------------------------------------------------------
  scenario:
    use: simulation.trajectory
    with: { scenario: scenarios/poker-flat-1978-despun.yaml }
  sheet_down:  # 95-170 s, about 5e-6 A/m^2 into the ionosphere
    use: fieldmodels.sheet_current
    with: { t_enter_s: 95, t_exit_s: 170, J_A_per_m2: -5e-6 }
    in: { main: igrf.model, trajectory: scenario.trajectory, flight: scenario.meta }
  sheet_up:  # 170-220 s, about 4e-6 A/m^2 out of it
    use: fieldmodels.sheet_current
    with: { t_enter_s: 170, t_exit_s: 220, J_A_per_m2: 4e-6 }
    in: { main: igrf.model, trajectory: scenario.trajectory, flight: scenario.meta }
  field:
    use: fieldmodels.composite
    in: { main: igrf.model, perturbations: [sheet_down.perturbation, sheet_up.perturbation] }
  stars:  # BSC5 (Debian's xplanet) to V 6.5: the simulated sky and the identification's
    use: starsensor.catalogue
  flight:
    use: simulation.flight
    with: { scenario: scenarios/poker-flat-1978-despun.yaml }
    in: { field: field.model, trajectory: scenario.trajectory, flight: scenario.meta,
          catalogue: stars.catalogue }

  # --- The star camera of the despun phase -----------------------------------------------
  camera:  # per frame: extraction, identification (lost in space, then tracking), attitude
    use: starsensor.camera_attitude
    in: { catalogue: stars.catalogue, frames: flight.camera_frames, images: flight.camera_images,
          flight: flight.meta, trajectory: flight.trajectory }
  camera_history:  # the body attitude per frame with its rates; the slit sensor's history table
    use: starsensor.camera_history
    in: { attitudes: camera.attitudes, flight: flight.meta }
  camera_scores:  # against the simulator's truth
    use: starsensor.camera_scores
    in: { attitudes: camera.attitudes, truth_camera: flight.truth_camera,
          body: camera_history.body }

  # --- The magnetometer of the spinning phase (the main job's stages) ---------------------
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
  truth:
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

# What the run folder gets: the camera's products and the magnetometer's; the frames stay in
# memory (flight.camera_images is a short YAML), `larmor simulate` writes them as PNG.
outputs:
  - flight.meta
  - flight.trajectory
  - flight.camera_frames
  - flight.camera_images
  - flight.truth_camera
  - flight.truth_spins
  - camera.attitudes
  - camera.stars
  - camera.quantities
  - camera_history.body
  - camera_history.history
  - camera_history.quantities
  - camera_scores.scores
  - camera_scores.quantities
  - per_spin.per_spin
  - coning.parameters
  - coning.quantities
  - theta_c.fit
  - theta_c.quantities
  - truth.quantities
  - scores.quantities
  - summary.summary
  - report.page
