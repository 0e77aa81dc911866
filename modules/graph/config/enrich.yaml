# Map enrichment across drives (paper B: the back end's optimised landmarks feed the map of the
# next drive). The Path-Map chain of config/pathmap.yaml (landmarks, Path-Map filter, graph); the three
# runs of `modules/graph/tools/enrich_experiment` set the feature files with --param:
#   drive 1:  modules.graph.map_out=MAP1.csv                       (OSM point features only)
#   drive 2:  modules.mcl.pathmap.features_csv=MAP1.csv modules.graph.features_csv=MAP1.csv
#   full map: the same with data/sim_features/XX.csv and modules.graph.features_cov_known=true
# The landmarks the scenario's LANDMARK_OBS see are SIMULATED (data/sim_features/README.md).
# Another sequence: --param modules.mcl.osm=... --param modules.graph.osm=... (kitti_XX.osm).
bus:
  url: "memq://"
  stats_period_s: 1.0
modules:
  mcl:
    osm: ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_07.osm
    # Paper B's Path-Map filter; its features: the extract's OSM point features (features_csv
    # empty: drive 1), the enriched map (drive 2) or the simulated full map (the reference).
    filter: pathmap
    pathmap:
      features_csv: ""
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
    # The osm gives the projection (the mcl's) of features_csv and of map_out. Drive 1 has no
    # features here (the OSM extract's are not a feature CSV; near the KITTI drives they are
    # few or none); drive 2 sets features_csv to drive 1's map_out with features_cov_known
    # false (self-registered landmarks get a robust prior, not a fixed node).
    osm: ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_07.osm
    features_csv: ""
    features_cov_known: false
    map_out: ""               # the enriched map, written at the end of the run
    enrich:
      # The marginals of a drive without map features miss the frame error the filter's
      # correlated priors leave: on 07 the saved landmarks' NEES against the simulated map was
      # 5.4 with a 0.2 m floor, 2.1 (consistent: 2) with 0.5 m.
      min_sigma_m: 0.5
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
