name: [a, b]
launch_utc: 1978-03-09T08:13:10Z
station:
  lat_deg: .nan
  lon_deg: 1e400
magnetometer: { K_Hz_per_nT: -1, f_R_Hz: 0, bias: 3 }
