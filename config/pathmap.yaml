# Paper B: the stereo car of config/kitti_stereo.yaml plus roadside landmarks, the Path-Map
# filter with the landmark likelihood and the graph with map-feature edges:
#   VO_DELTA, PLACE_MATCH, LANDMARK_TRACKS --mcl (pathmap)--> POSE_MCL
#   LANDMARK_OBS, VO_DELTA --landmarks--> LANDMARK_TRACKS
#   VO_DELTA, POSE_MCL, LANDMARK_TRACKS --graph--> POSE_SMOOTHED, MAP_UPDATE (2 Hz)
# The landmarks are SIMULATED roadside features (data/sim_features/README.md): the OSM extracts
# have almost none near the drives. Results with them are results on simulated landmarks.
# Run from the project root (data in ../shared; from a worktree the ../shared paths resolve too):
#   maploc scenario --seq 07 --features data/sim_features/07.csv --out out/s07.lcm
#   maploc run --config config/pathmap.yaml --replay out/s07.lcm --lockstep --record out/run07.lcm
#   maploc eval-run --log out/run07.lcm
#   maploc eval --seq 07 --config config/pathmap.yaml --features data/sim_features/07.csv   # scored
# Another drive (00, 05, 09): the map and the features must be the scenario's (`maploc eval --seq S`
# sets the osm and features keys), e.g. for `run`: sed 's/07/00/g' config/pathmap.yaml > out/pm00.yaml
bus:
  url: "memq://"
  stats_period_s: 1.0
modules:
  camera:
    log: out/kitti_06.lcm # written by: maploc kitti2lcm --kitti data/kitti_06 --out out/kitti_06.lcm
    rate_hz: 10
    stamp: clock
  vo:
    calib: data/kitti_06/calib.txt
  placerec:
    # Place recognition on the left camera, as in config/kitti_stereo.yaml: off until its
    # left-camera input and a database of the drive are configured here.
    enabled: false
  mcl:
    osm: ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_07.osm
    filter: pathmap
    pathmap:
      features_csv: data/sim_features/07.csv   # paper B's map features (the landmark likelihood)
  landmarks:
    tracker:
      # The tracker's motion model knows only the VO's white noise; the scenario's VO has a 2 %
      # scale error, so tracks were overconfident (`maploc landmarks eval` mean NEES 12, expected
      # 2). 4 % of the distance moved as extra motion noise gives NEES 3.3-3.9 and RMSE 0.19-0.20 m
      # (00, 07); with it the graph's feature gate keeps passing and the smoother stays anchored
      # (05 smoothed 1.38 -> 0.64 m).
      extra_motion_sigma_rel: 0.04
  graph:
    optimize_hz: 2            # DESIGN: 1-2 Hz
    # Eq. 12: landmarks matched to these features; their covariance (0.3 m) is declared, so
    # matched landmarks become fixed nodes (paper B). The osm gives the projection (the mcl's).
    osm: ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_07.osm
    features_csv: data/sim_features/07.csv
    features_cov_known: true
    builder:
      # The scenario's VO error (sim/include/maploc/sim/scenario.hpp, trans_pct 2.5, rot 0.01
      # deg/m): OU scale error std 2.5 % x 0.8 = 2 %, correlation 150 m; OU heading-rate bias
      # std 0.01 x 1.7 = 0.017 deg/m, correlation 100 m. The graph adds their OU-integrated
      # variance matched at one correlation length (BuilderParams::odom_*_bias_*).
      odom_scale_bias_std: 0.02
      odom_scale_bias_corr_m: 150
      odom_heading_bias_std_rad_per_m: 0.000296705972839036   # 0.017 deg/m
      odom_heading_bias_corr_m: 100
      # The filter's error is correlated in time: `maploc eval-run` measured 7-17 s (07 7.2,
      # 00 16.9, 05 9.2, 09 8.8). One prior per second, inflated by (1 + rho) / (1 - rho),
      # rho = exp(-1 s / 10 s), instead of the ad-hoc x3 on every keyframe.
      prior_interval_s: 1.0
      prior_correlation_s: 10
      prior_cov_inflation: 1
      # While map features anchored the graph within the last 100 keyframes, a persistently
      # disagreeing filter is not followed (no restart).
      reset_anchor_keyframes: 100
      solver:
        max_solve_ms: 60      # solver budget per step [ms]
