map:
  osm:
    lane_width_m: 3.5ннн[31m
