#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/) from the project's own
data and from logs its commands produce; each seed is a few KB. Run from the repository root:

  build/bin/maploc kitti2lcm --kitti data/kitti_06 --gps data/kitti_06/gps.csv --out out/k06.lcm
  build/bin/maploc scenario --seq 07 --features data/sim_features/07.csv --out out/s07.lcm
  build/bin/maploc run --config config/kitti_scenario_chain.yaml --replay out/s07.lcm --lockstep --record out/run07.lcm
  build/bin/maploc placedb build --kitti data/kitti_06 --spacing 100 --out out/k06_1.pdb
  PYTHONPATH=build/lcmtypes .venv/bin/python tests/fuzz/make_corpus.py out/k06.lcm out/run07.lcm out/k06_1.pdb
"""
import os
import sys
import xml.etree.ElementTree as ET

import lcm
import maploc

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")
MAX_SEED = 4096
# The order of MAPLOC_FOR_EACH_LCM_TYPE: the .lcm files sorted by name (lcmtypes/CMakeLists.txt).
TYPES = sorted(f[:-4] for f in os.listdir("lcmtypes") if f.endswith(".lcm"))


def write(target, name, data):
    os.makedirs(os.path.join(OUT, target), exist_ok=True)
    with open(os.path.join(OUT, target, name), "wb") as f:
        f.write(data)


def message_seed(type_name, encoded):
    # fuzz_messages.cpp: byte 0 = type index with bit 7 clear (the harness adds the fingerprint).
    return bytes([TYPES.index(type_name)]) + encoded[8:]


def small_image(src, width=24, height=12, x0=600, y0=180):
    """A crop of a real KITTI image (mono8) as an image_t."""
    img = maploc.image_t()
    img.utime, img.seq = src.utime, src.seq
    img.width, img.height, img.stride, img.pixel_format = width, height, width, src.pixel_format
    rows = [src.data[(y0 + r) * src.stride + x0:(y0 + r) * src.stride + x0 + width] for r in range(height)]
    img.data = b"".join(rows)
    img.size = len(img.data)
    return img


def messages(kitti_log, run_log):
    fingerprints = {getattr(maploc, t)._get_packed_fingerprint(): t for t in TYPES}
    best = {}
    for path in (run_log, kitti_log):
        for ev in lcm.EventLog(path, "r"):
            t = fingerprints.get(ev.data[:8])
            if t is None or len(ev.data) > MAX_SEED:
                continue
            seeds = best.setdefault(t, [])
            if len(seeds) < 2:
                seeds.append(ev.data)
            elif len(ev.data) > len(seeds[1]):
                seeds[1] = ev.data  # the largest that fits: arrays with elements
        if path == kitti_log:
            for ev in lcm.EventLog(path, "r"):
                if ev.channel == "CAMERA_STEREO":
                    stereo = maploc.stereo_frame_t.decode(ev.data)
                    break
    for t, seeds in best.items():
        for k, data in enumerate(seeds):
            write("messages", "%s_%d" % (t, k), message_seed(t, data))
    # Image types from crops of the first real stereo pair (the full messages are 0.9 MB).
    left, right = small_image(stereo.left), small_image(stereo.right)
    write("messages", "image_t_0", message_seed("image_t", left.encode()))
    stereo.left, stereo.right = left, right
    write("messages", "stereo_frame_t_0", message_seed("stereo_frame_t", stereo.encode()))
    pano = maploc.pano_frame_t()
    pano.utime, pano.seq, pano.frame_index, pano.num_cameras = stereo.utime, 0, 0, 2
    pano.cameras = [left, right]
    write("messages", "pano_frame_t_0", message_seed("pano_frame_t", pano.encode()))
    # Types no recorded run carries (the lockstep run publishes no STATS_; BENCH_PING is the bus
    # benchmark's): constructed with values of the kind a run reports.
    inp = maploc.input_stats_t()
    inp.channel, inp.received, inp.dropped, inp.seq_gaps, inp.decode_errors, inp.age_ms = "VO_DELTA", 1100, 2, 1, 0, 12.5
    write("messages", "input_stats_t_0", message_seed("input_stats_t", inp.encode()))
    st = maploc.module_stats_t()
    st.utime, st.seq, st.module, st.period_ms, st.steps, st.deadline_misses = stereo.utime, 3, "mcl", 100.0, 1100, 0
    st.step_p50_ms, st.step_p99_ms, st.step_max_ms, st.lateness_p99_ms, st.lateness_max_ms = 2.1, 6.3, 9.8, 0.4, 1.2
    st.latency_p50_ms, st.latency_p99_ms, st.latency_max_ms = 11.0, 38.0, 52.0
    st.num_inputs, st.inputs = 1, [inp]
    st.num_counters, st.counter_names, st.counter_values = 2, ["reinit", "no_vo"], [1, 0]
    write("messages", "module_stats_t_0", message_seed("module_stats_t", st.encode()))
    ping = maploc.bench_ping_t()
    ping.utime, ping.seq, ping.hop, ping.hop_utime = stereo.utime, 7, 2, [stereo.utime, stereo.utime + 180] + [0] * 6
    write("messages", "bench_ping_t_0", message_seed("bench_ping_t", ping.encode()))
    return best


def lcm_logs(kitti_log, run_log):
    for name, path, skip in (("run07_head.lcmlog", run_log, {"CONFIG"}), ("k06_head.lcmlog", kitti_log, {"CAMERA_STEREO"})):
        tmp = os.path.join(OUT, name + ".tmp")
        out = lcm.EventLog(tmp, "w", overwrite=True)
        total = 0
        for ev in lcm.EventLog(path, "r"):
            if ev.channel in skip:
                continue
            if total + len(ev.data) + len(ev.channel) + 28 > MAX_SEED:
                break
            out.write_event(ev.timestamp, ev.channel, ev.data)
            total += len(ev.data) + len(ev.channel) + 28
        out.close()
        with open(tmp, "rb") as f:
            write("lcm_log", name, f.read())
        os.remove(tmp)


def osm():
    root = ET.parse("data/kitti_06/kitti_06.osm").getroot()
    nodes = {n.get("id"): n for n in root.iter("node")}
    ways = [w for w in root.iter("way")
            if any(t.get("k") == "highway" and t.get("v") in ("residential", "secondary", "tertiary", "primary")
                   for t in w.iter("tag"))]
    for k, way in enumerate(ways[:2]):
        refs = [nd.get("ref") for nd in way.iter("nd")][:12]
        for nd in list(way.iter("nd"))[len(refs):]:
            way.remove(nd)
        body = "".join(ET.tostring(nodes[r], encoding="unicode") for r in refs if r in nodes)
        xml = "<?xml version='1.0' encoding='UTF-8'?>\n<osm version=\"0.6\" generator=\"maploc make_corpus\">\n" + \
              body + ET.tostring(way, encoding="unicode") + "</osm>\n"
        write("osm", "kitti_06_way%d.osm" % k, xml.encode()[:MAX_SEED * 2])


def g2o():
    for name in ("intel_g2o_edition", "manhattan_olson_3500"):
        lines = open("tests/data/graph/%s.g2o" % name).read().splitlines()
        vertices = [l for l in lines if l.startswith("VERTEX")][:25]
        ids = {l.split()[1] for l in vertices}
        edges = [l for l in lines if l.startswith("EDGE") and l.split()[1] in ids and l.split()[2] in ids]
        # byte 0 of a g2o seed: bit 0 = skip unknown tags (fuzz_g2o.cpp)
        write("g2o", name + "_head.g2o", b"\0" + ("\n".join(vertices + edges + ["FIX 0"]) + "\n").encode())


def placedb(path):
    data = open(path, "rb").read()
    write("placedb", "kitti_06_1node.pdb", b"\1" + data)  # bit 0 set: the harness rewrites the checksum
    write("placedb", "kitti_06_1node_raw.pdb", b"\0" + data)


def config():
    write("config", "map_solver.yaml", b"""map:
  projection:
    kind: utm
    auto_origin: false
    origin_lat_deg: 49.05
    origin_lon_deg: 8.39
  osm:
    drivable_highways: [primary, secondary, residential]
    feature_tags: ["natural=tree", "highway=street_lamp"]
    lane_width_m: 3.5
  raster:
    resolution_m: 0.5
    margin_m: 20
solver:
  method: gauss-newton
  ordering: amd
  max_iterations: 20
  max_solve_ms: 100
  use_chord_test: true
""")
    for name in ("kitti_demo.yaml", "live_udpm.yaml"):
        write("config", name, open("config/" + name, "rb").read())


def main():
    kitti_log, run_log, pdb = sys.argv[1:4]
    messages(kitti_log, run_log)
    lcm_logs(kitti_log, run_log)
    osm()
    g2o()
    placedb(pdb)
    config()


if __name__ == "__main__":
    main()
