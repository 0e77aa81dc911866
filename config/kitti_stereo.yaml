# The stereo car (paper A): camera -> vo -> placerec (left camera) -> mcl (road-constrained MCL on
# OpenStreetMap) -> graph (pose-graph smoother). One config for live, replay and evaluation:
#   maploc run --config config/kitti_stereo.yaml                          # live: the camera's log/driver
#   maploc scenario --seq 00 --out out/s00.lcm                            # a generated KITTI 00 drive
#   maploc run --config config/kitti_stereo.yaml --replay out/s00.lcm --lockstep --record out/run00.lcm
#   maploc eval-run --log out/run00.lcm
#   maploc eval --seq 00 --config config/kitti_stereo.yaml                # the same modules, scored (Table 1)
# A scenario log holds VO_DELTA and PLACE_MATCH: in `--replay` vo and placerec then idle (no
# images), and `maploc eval` does not run them (their outputs are in the log). The map is drive
# 00's; another drive: --param modules.mcl.osm=../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_07.osm
# (`maploc eval --seq S` sets it). Paths are relative to the directory maploc is started from.
bus:
  url: "memq://"          # one process; udpm://239.255.76.67:7667?ttl=0 to watch it with `maploc top`
  stats_period_s: 1.0
modules:
  camera:
    log: out/kitti_06.lcm # written by: maploc kitti2lcm --kitti data/kitti_06 --out out/kitti_06.lcm
    rate_hz: 10           # KITTI's stereo rate [Hz]
    stamp: clock          # utime = publish time, so downstream latency is measured from here
  vo:
    calib: data/kitti_06/calib.txt   # KITTI calib.txt of the bundled frames (P0/P1, baseline 0.537 m)
  placerec:
    # Place recognition on the left camera: DIRD against a 1-camera place database of the route,
    # built from a mapping drive (modules/placerec/README.md); for the bundled frames:
    #   maploc kitti2lcm --kitti data/kitti_06 --gps data/kitti_06/gps.csv --out out/kitti_06.lcm
    #   maploc placedb build --log out/kitti_06.lcm --image-channel CAMERA_STEREO --positions gnss \
    #     --osm data/kitti_06/kitti_06.osm --spacing 2 --out out/kitti_06_left.pdb
    #   maploc placedb fit --db out/kitti_06_left.pdb --log out/kitti_06.lcm --image-channel CAMERA_STEREO --positions gnss \
    #     --osm data/kitti_06/kitti_06.osm --same-radius 3 --different-radius 10
    # then --param modules.placerec.enabled=true (scripts/demo does all of it). Off by default so
    # the setup starts without a database (e.g. on generated drives, whose log has PLACE_MATCH).
    enabled: false
    input_type: stereo_left   # the left image of CAMERA_STEREO against a 1-camera database
    input: CAMERA_STEREO
    database: out/kitti_06_left.pdb
  mcl:
    osm: ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_00.osm
    filter: road          # paper A; `maploc run --print-config` lists the road: keys and defaults
    phase_ms: 50          # steps 50 ms after the camera's (VO's budget): capture -> POSE_MCL ~55 ms, not up to 150
  graph:
    optimize_hz: 2        # DESIGN: 1-2 Hz
    builder:
      # The VO error of the generated scenarios (sim/include/maploc/sim/scenario.hpp, trans_pct
      # 2.5, rot 0.01 deg/m): OU scale error std 2.5 % x 0.8 = 2 %, correlation 150 m; OU
      # heading-rate bias std 0.01 x 1.7 = 0.017 deg/m, correlation 100 m (BuilderParams::odom_*).
      odom_scale_bias_std: 0.02
      odom_scale_bias_corr_m: 150
      odom_heading_bias_std_rad_per_m: 0.000296705972839036   # 0.017 deg/m
      odom_heading_bias_corr_m: 100
      # The filter's error is correlated in time (`maploc eval-run`: 7-17 s on 00, 05, 07, 09):
      # one prior per second, inflated by (1 + rho) / (1 - rho), rho = exp(-1 s / 10 s).
      prior_interval_s: 1.0
      prior_correlation_s: 10
      prior_cov_inflation: 1
      solver:
        max_solve_ms: 60  # solver budget per step [ms]
