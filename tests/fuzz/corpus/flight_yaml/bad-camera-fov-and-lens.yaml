name: x
launch_utc: 1978-13-45T99:00:00Z
station: { lat_deg: 91, lon_deg: 0 }
star_camera: { q_body_from_camera: [0, 0, 0, 0], fov_deg: 190, focal_length_mm: 50 }
