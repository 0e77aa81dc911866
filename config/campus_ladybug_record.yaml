# The mapping drive of config/campus_ladybug.yaml: the same two sensor sources (six-camera head and
# stereo pair), nothing else, recorded to build the place database from (modules/placerec/README.md,
# "A place database from a mapping drive"). The recording also replays the whole setup:
#   maploc run --config config/campus_ladybug_record.yaml --record out/campus_drive.lcm
#   maploc run --config config/campus_ladybug.yaml --replay out/campus_drive.lcm
bus:
  url: "memq://"
  stats_period_s: 1.0
modules:
  camera:                 # the stereo pair: CAMERA_STEREO at 10 Hz, GROUND_TRUTH
    kitti: data/kitti_06
    rate_hz: 10
    stamp: clock
  pano:                   # the panoramic head: CAMERA_PANO, GNSS; a mapping drive keeps every
    type: pano_camera     # frame (10 Hz) for a dense database; localization runs it at 2 Hz
    rig: data/rig_06
    rate_hz: 10
    frame_step: 1
    stamp: clock
    ground_truth_channel: ""
