# Live on the host's multicast bus: the camera replays a KITTI folder at 10 Hz; watch it with
#   maploc top            (or: maploc spy)
bus:
  url: "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=33554432"   # big buffer: stereo pairs are ~0.9 MB
modules:
  camera:
    kitti: data/kitti_06
    rate_hz: 10
    loop: true
    thread: {cpus: [], policy: other, priority: 0}
