# Star-camera frames on their own solved lost in space: a star_camera.csv (frame, t_rx_s, file,
# exposure_s, optionally fov_deg) and the images it names, against Debian's BSC5. No flight
# folder: times stay receiver times, and the lens is the field-of-view range (5-20 deg by
# default) unless the csv's fov_deg or --set camera.fov_deg gives it. One attitude per frame
# (RA, Dec, roll as tetra3 defines it, the camera-to-J2000 quaternion, sigmas, the matched count
# and the false-match probability), and the stars with their catalogue matches.
#   larmor run pipelines/solve-star-frames.yaml --set frames.path=/data/night-sky/star_camera.csv \
#     --print camera.attitudes
larmor: 1
name: solve-star-frames
stages:
  frames:
    use: telemetry.camera_frames
    with: { path: star_camera.csv }
  stars:  # the star catalogue (Debian's BSC5 to V 6.5; path: any file in its layout)
    use: starsensor.catalogue
  camera:
    use: starsensor.camera_attitude
    in: { catalogue: stars.catalogue, frames: frames.frames }
outputs: [camera.attitudes, camera.stars, camera.quantities]
