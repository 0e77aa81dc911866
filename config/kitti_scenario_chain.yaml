# The whole localisation chain on a generated KITTI scenario (issue 7, online acceptance):
#   VO_DELTA, PLACE_MATCH --mcl--> POSE_MCL
#   LANDMARK_OBS, VO_DELTA --landmarks--> LANDMARK_TRACKS
#   VO_DELTA, POSE_MCL, LANDMARK_TRACKS --graph--> POSE_SMOOTHED, MAP_UPDATE (2 Hz)
# Paths are relative to the directory maploc is started from (the project root, data in ../shared).
#   maploc scenario --seq 07 --out out/s07.lcm
#   maploc map info --map ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_07.osm --features-csv out/kitti_07_features.csv
#   maploc run --config config/kitti_scenario_chain.yaml --replay out/s07.lcm --lockstep --record out/run07.lcm
#   maploc eval-run --log out/run07.lcm
# For another sequence change `osm` and `features_csv` (the map must be the scenario's).
bus:
  url: "memq://"
  stats_period_s: 1.0
modules:
  mcl:
    osm: ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_07.osm
    filter: road
  landmarks: {}
  graph:
    optimize_hz: 2            # DESIGN: 1-2 Hz
    max_solve_ms: 60          # solver budget per step [ms]
    features_csv: out/kitti_07_features.csv   # maploc map info --features-csv (OSM point features)
