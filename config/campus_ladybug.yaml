# Paper A's robot: a six-camera panoramic head (Ladybug2-class) plus a stereo pair.
#   CAMERA_PANO   --placerec--> PLACE_MATCH  --+
#   CAMERA_STEREO --vo-------->  VO_DELTA    --+--mcl--> POSE_MCL, PARTICLES (road map of OSM)
# The bundled data is a STAND-IN: the six cameras are crops of the KITTI 06 left frames
# (data/rig_06/README.md, not a Ladybug recording) and the stereo pair is data/kitti_06, the same
# 40 frames (47 m). Run from the project root; the place database comes from a mapping drive
# (modules/placerec/README.md, "A place database from a mapping drive"):
#   maploc run --config config/campus_ladybug_record.yaml --record out/campus_drive.lcm   # sensors only
#   maploc placedb build --log out/campus_drive.lcm --cameras 6 --positions gnss \
#     --osm data/kitti_06/kitti_06.osm --spacing 2 --out out/campus_ladybug.pdb
#   maploc placedb fit --db out/campus_ladybug.pdb --log out/campus_drive.lcm --positions gnss \
#     --osm data/kitti_06/kitti_06.osm --same-radius 3 --different-radius 10
#   maploc run --config config/campus_ladybug.yaml                               # live: the rig folders
#   maploc run --config config/campus_ladybug.yaml --replay out/campus_drive.lcm   # or the recording
bus:
  url: "memq://"          # one process; udpm://239.255.76.67:7667?ttl=0 to watch it with `maploc top`
  stats_period_s: 1.0
modules:
  camera:                 # the stereo pair: CAMERA_STEREO at 10 Hz, GROUND_TRUTH
    kitti: data/kitti_06
    rate_hz: 10
    stamp: clock
  pano:                   # the panoramic head: CAMERA_PANO at 2 Hz (DESIGN: 1-2 Hz), GNSS
    type: pano_camera
    rig: data/rig_06
    rate_hz: 2
    frame_step: 5         # the rig's frames are 10 Hz: every 5th keeps the drive's pace
    stamp: clock
    ground_truth_channel: ""   # the stereo camera publishes GROUND_TRUTH of the same drive
  vo:
    calib: data/kitti_06/calib.txt   # KITTI calib.txt of the stereo pair (P0/P1, baseline 0.537 m)
  placerec:
    input_type: pano      # all six cameras of CAMERA_PANO
    database: out/campus_ladybug.pdb
  mcl:
    osm: data/kitti_06/kitti_06.osm
    filter: road
    phase_ms: 50          # steps 50 ms after the camera's (VO's budget): capture -> POSE_MCL ~55 ms, not up to 150
