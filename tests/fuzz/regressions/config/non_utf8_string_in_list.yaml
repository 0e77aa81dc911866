map:
  projection:
    kind: utm
    auto_origin: false
    origin_lat_deg: 49.05
    origin_lon_deg: 8.39
  osm:
    drivable_highways: [primary, secondary, residenÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿ100
  utural=tree", "highway=street_lamp"]
    lane_width_m: 3.5
  raster:
  
