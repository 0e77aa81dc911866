# The mcl module alone on a scenario log (maploc scenario --seq 07 --out /tmp/s07.lcmlog):
#   maploc run --config modules/mcl/config/mcl_kitti07.yaml --replay /tmp/s07.lcmlog --lockstep --record /tmp/s07_out.lcmlog
bus:
  url: "memq://"
modules:
  mcl:
    osm: ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_07.osm
    filter: road               # or pathmap: paper B's landmark likelihood on paper A's particles
    particles_out: 200
    # landmark_sigma_m: 0.3    # pathmap: std of a track's latest body-frame measurement [m]
    # The filter's parameters (every field: `maploc run --config ... --print-config`):
    road:                      # filter: road (mcl::RoadMclParams)
      num_particles: 1000      # half the filter's default (2000, what eval and config/kitti_stereo.yaml run)
      # preset: paper_a        # paper A's filter with the extensions off
      # chamfer_sigma_m: 2.0
    # pathmap:                 # filter: pathmap (pathmap::PathMapConfig), instead of road:
    #   features_csv: data/sim_features/07.csv   # else the OSM point features
    #   engine: window         # or pose
    #   window: {road: {num_particles: 1000}, measurement: {gate_chi2: 9.21}}
