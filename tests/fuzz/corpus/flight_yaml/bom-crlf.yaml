name: bom
launch_utc: 1978-03-09T08:13:10Z
station: {lat_deg: 1, lon_deg: 2}
