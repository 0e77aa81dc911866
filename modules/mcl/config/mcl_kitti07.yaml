# The mcl module alone on a scenario log (maploc scenario --seq 07 --out /tmp/s07.lcmlog):
#   maploc run --config modules/mcl/config/mcl_kitti07.yaml --replay /tmp/s07.lcmlog --lockstep --record /tmp/s07_out.lcmlog
bus:
  url: "memq://"
modules:
  mcl:
    osm: ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_07.osm
    filter: road               # or pathmap: paper B's landmark likelihood on paper A's particles
    # pathmap only: features_csv: data/sim_features/07.csv (else the OSM point features), and the
    # std of a track's latest body-frame measurement, landmark_sigma_m: 0.3 [m]
    num_particles: 1000
    particles_out: 200
