name: star-flight
launch_utc: 1978-03-09T08:13:10Z
station: { lat_deg: 65.12, lon_deg: -147.48, height_m: 200 }
magnetometer:
  K_Hz_per_nT: 3.49854
  f_R_Hz: 1000000
  bias: { B0_nT: 9957, gamma_deg: 7.78, psi0_deg: 22.6 }
star_sensor:
  eta_deg: 45
  fov_deg: 2.5
  slit_width_deg: 0.1
  sample_rate_Hz: 2000
  t0_s: 90
  limiting_magnitude: 5.5
star_camera:
  q_body_from_camera: [0.7071, 0, 0.7071, 0]
  pixel_size_um: 6.5
  focal_length_mm: 50
  fov_min_deg: 5
  fov_max_deg: 20
  distortion_k1: -0.01
