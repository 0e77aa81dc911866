# The demo pipeline on the bundled KITTI 06 micro log (scripts/demo). Paths are relative to the
# directory maploc is started from (scripts/demo runs from the project root).
# `maploc run --config config/kitti_demo.yaml --print-config` shows every key with its default.
bus:
  url: "memq://"          # one process; use udpm://239.255.76.67:7667?ttl=0 to see it from `maploc top`
  stats_period_s: 1.0
modules:
  camera:
    log: out/kitti_06.lcm # written by: maploc kitti2lcm --kitti data/kitti_06 --out out/kitti_06.lcm
    rate_hz: 10           # fixed replay rate [Hz] (the KITTI recording itself runs at 9.6 Hz)
    stamp: clock          # utime = publish time, so downstream latency is measured from here
  vo:
    calib: data/kitti_06/calib.txt   # KITTI calib.txt of the bundled frames (P0/P1, baseline 0.537 m)
