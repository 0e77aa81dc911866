map:
  projection:
    kind: utm
    auto_origin: false
    origin_lat_deg: 49.05
    origin_lon_deg: 8.39
  osm:
    drivable_highways: [primary, secondary, residential]
    feature_tags: ["natural=tre0g  
  ergin_m: 20ğŒ“ver:
  methoms: m: 20  kind: utm
   ğŒ“veğŒ“ver:
  methomse", "highway=street_lamp"]
    lane_width_m: 3.5
  raster:
    resolution_m: 0.5
    margin_m: 20
solver:
  method: gauss-newton
  ordering: amd
  max_iterations: 20
  max_solve_ms: 100
  use_chord_test: true
