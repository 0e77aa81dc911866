#!/usr/bin/env python3
"""The fault table: each row a scripted fault through the real modules, with its measured outcome.

The chain is the localisation chain of config/pathmap.yaml (road filter) without the graph
(landmarks + mcl on the KITTI 07 OSM map), fed a `maploc scenario` log of KITTI 07 (simulated
VO, place matches and landmark observations from the real drive; ground truth from KITTI). Each
row edits that log (or asks the scenario generator, or the runtime's fault keys) for one fault,
runs the chain, and scores the recording against GROUND_TRUTH:

  err      position error of POSE_MCL against ground truth [m] (p95 over the run after the
           filter's first STATE_OK, and max inside the fault window)
  3sigma   fraction of POSE_MCL inside the fault window with err <= 3 sqrt(trace Sigma_xy): for a
           consistent Gaussian estimate it is >= P(chi2_1 <= 9) = 0.997 (the worst case, all the
           variance along one axis)
  recovery time from the end of the fault until the error stays within the clean run's
           envelope (2 x its p95 error) for 1 s
  lost     messages the chain received but that are missing from its recording

Nothing here is typed in: every number is measured by this run. Data: ../shared/data (the
KITTI poses and the OSM extract); without it the script says so and exits 2.

usage: tools/faults/fault_table.py [--maploc build/bin/maploc] [--work out/faults] [--frames 600]
Last line: RESULT {json}
"""
import argparse
import bisect
import json
import math
import os
import random
import re
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def die(msg, code=2):
    print("fault_table: error: " + msg, file=sys.stderr)
    sys.exit(code)


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--maploc", default=os.path.join(ROOT, "build", "bin", "maploc"))
    ap.add_argument("--lcmtypes", default=None, help="folder with the generated Python lcmtypes (build/lcmtypes)")
    ap.add_argument("--data", default=os.path.join(os.path.dirname(ROOT), "shared", "data"))
    ap.add_argument("--work", default=os.path.join(ROOT, "out", "faults"))
    ap.add_argument("--seq", default="07")
    ap.add_argument("--frames", type=int, default=600, help="scenario frames (10 Hz)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", default="", help="run only the rows whose fault matches this regex (the clean run always)")
    a = ap.parse_args()
    if a.lcmtypes is None:
        a.lcmtypes = os.path.join(os.path.dirname(os.path.dirname(a.maploc)), "lcmtypes")
    return a


A = parse_args()
sys.path.insert(0, A.lcmtypes)
try:
    import lcm
    from maploc import (config_t, ground_truth_t, landmark_obs_t, module_stats_t, place_match_t, pose_mcl_t,
                        vo_delta_t)
except ImportError as e:
    die(f"{e}: run with the project's venv python and --lcmtypes BUILD/lcmtypes")

OSM = os.path.join(A.data, "kitti_gps_osm_karlsruhe", "osm", f"kitti_{A.seq}.osm")
if not os.path.exists(OSM):
    die(f"{OSM} not found: the fault table needs the KITTI OSM extracts and poses in {A.data} (see ../shared/data/README.md)")
if not os.access(A.maploc, os.X_OK):
    die(f"{A.maploc}: not an executable (build first: scripts/build)")


# ---- logs ------------------------------------------------------------------------------------

def read_log(path):
    return [(ev.timestamp, ev.channel, ev.data) for ev in lcm.EventLog(path, "r")]


def write_log(path, events):
    log = lcm.EventLog(path, "w", overwrite=True)
    for t, ch, d in events:
        log.write_event(t, ch, d)
    log.close()


def run_chain(name, log, extra=(), lockstep=True, speed=None):
    """Runs the chain on a log; returns (rc, stderr, summary, recording path, wall seconds)."""
    rec = os.path.join(A.work, name + ".run.lcm")
    cmd = [A.maploc, "run", "--config", CFG, "--replay", log, "--no-progress", "--record", rec]
    cmd += ["--lockstep"] if lockstep else ["--speed", str(speed or 1)]
    cmd += list(extra)
    t0 = time.time()
    p = subprocess.run(cmd, capture_output=True, text=True)
    return p.returncode, p.stderr, p.stdout, rec, time.time() - t0


# ---- scoring ---------------------------------------------------------------------------------

def decode_run(rec):
    poses, gt, stats = [], {}, {}
    for t, ch, d in read_log(rec):
        if ch == "POSE_MCL":
            poses.append(pose_mcl_t.decode(d))
        elif ch == "GROUND_TRUTH":
            g = ground_truth_t.decode(d)
            gt[g.utime] = g
        elif ch.startswith("STATS_"):
            try:
                stats.setdefault(ch, []).append((t, module_stats_t.decode(d)))
            except Exception:
                pass
    return poses, gt, stats


def gt_at(gt_times, gt, t):
    """Ground truth at utime t: the message itself, else linear between its neighbours (the
    filter publishes at its own step times while it predicts without VO)."""
    g = gt.get(t)
    if g is not None:
        return (g.x, g.y) if g.has_map_pose else None
    i = bisect.bisect_left(gt_times, t)
    if i == 0 or i == len(gt_times):
        return None
    a, b = gt[gt_times[i - 1]], gt[gt_times[i]]
    if not (a.has_map_pose and b.has_map_pose) or gt_times[i] - gt_times[i - 1] > 200_000:
        return None
    f = (t - gt_times[i - 1]) / (gt_times[i] - gt_times[i - 1])
    return a.x + f * (b.x - a.x), a.y + f * (b.y - a.y)


def errors(poses, gt):
    """[(utime, err, 3sigma bound)] after the first STATE_OK."""
    out, ok = [], False
    gt_times = sorted(gt)
    for m in poses:
        ok = ok or m.state == pose_mcl_t.STATE_OK
        xy = gt_at(gt_times, gt, m.utime) if ok else None
        if xy is None:
            continue
        e = math.hypot(m.x - xy[0], m.y - xy[1])
        s = math.sqrt(max(0.0, m.cov[0] + m.cov[4]))
        out.append((m.utime, e, 3 * s))
    return out


def p95(v):
    v = sorted(v)
    return v[min(len(v) - 1, int(0.95 * len(v)))] if v else float("nan")


def recovery_s(errs, t_end, envelope, hold_us=1_000_000):
    """Seconds from t_end until the error stays <= envelope for hold_us (nan: never)."""
    start = None
    for t, e, _ in errs:
        if t < t_end:
            continue
        if e <= envelope:
            start = t if start is None else start
            if t - start >= hold_us:
                return max(0.0, (start - t_end) * 1e-6)
        else:
            start = None
    return float("nan")


def window_stats(errs, t0, t1):
    w = [(e, b) for t, e, b in errs if t0 <= t <= t1]
    if not w:
        return float("nan"), float("nan"), 0
    return max(e for e, _ in w), sum(e <= b for e, b in w) / len(w), len(w)


def published(summary, channel):
    m = re.search(r"-> %s\s+published (\d+)" % channel, summary)
    return int(m.group(1)) if m else 0


def received(summary, module_channel):
    m = re.search(r"<- %s\s+\S+ received (\d+), dropped (\d+)" % module_channel, summary)
    return (int(m.group(1)), int(m.group(2))) if m else (0, 0)


def recorded(rec, channel):
    return sum(1 for _, ch, _ in read_log(rec) if ch == channel) if os.path.exists(rec) else 0


def last_counters(stats, ch):
    if ch not in stats:
        return {}
    m = stats[ch][-1][1]
    return dict(zip(m.counter_names, m.counter_values))


# ---- the rows --------------------------------------------------------------------------------

ROWS = []


def wanted(fault):
    return not A.only or re.search(A.only, fault) is not None


def row(fault, outcome, ok, recovery=float("nan"), **numbers):
    ROWS.append({"fault": fault, "outcome": outcome, "ok": bool(ok), "recovery_s": recovery, **numbers})
    print(f"  {'ok  ' if ok else 'FAIL'} {fault}: {outcome}", flush=True)


def scenario(name, *args):
    out = os.path.join(A.work, name + ".lcm")
    cmd = [A.maploc, "scenario", "--data", A.data, "--seq", A.seq, "--max-frames", str(A.frames), "--seed",
           str(A.seed), "--out", out, *args]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        die(f"{' '.join(cmd)} failed: {p.stderr.strip()}")
    return out


def lockstep_row(name, log, t0, t1, fault, clean_env, check_cov=False):
    rc, err, summ, rec, _ = run_chain(name, log)
    poses, gt, _ = decode_run(rec)
    errs = errors(poses, gt)
    emax, cover, n = window_stats(errs, t0, t1)
    rec_s = recovery_s(errs, t1, clean_env)
    lost = published(summ, "POSE_MCL") - recorded(rec, "POSE_MCL")
    ok = rc == 0 and lost == 0 and not math.isnan(rec_s) and n > 0
    if check_cov:
        ok = ok and cover >= 0.997
    # From the end of the fault until the error is back in the envelope.
    after = ""
    if not math.isnan(rec_s) and rec_s > 0:
        _, cover_after, n_after = window_stats(errs, t1, t1 + int(rec_s * 1e6))
        after = f" ({cover_after:.3f} of the {n_after} poses until then)"
    row(fault, f"rc {rc}; max err in window {emax:.2f} m; within 3 sigma {cover:.3f} of {n} poses; "
        f"recovered after {rec_s:.1f} s{after}; lost {lost}", ok, rec_s, max_err_m=emax, within_3sigma=cover,
        poses_in_window=n, lost=lost)
    return errs


class Ctx:
    """The clean scenario and what every row measures against."""
    base = ""          # the clean scenario log
    ev = []            # its events (utime, channel, bytes)
    vo_t = []          # VO_DELTA utimes
    mid = 0            # mid-run utime: where the windowed faults start
    clean_p95 = 0.0    # the clean run's p95 error [m]
    env = 0.0          # recovery envelope: 2 x clean_p95 [m]
    rnd = None


C = Ctx()
CAMERA_CHANNELS = {"VO_DELTA", "PLACE_MATCH", "LANDMARK_OBS"}


def row_clean():
    rc, err, summ, rec, _ = run_chain("clean", C.base)
    poses, gt, _ = decode_run(rec)
    clean = errors(poses, gt)
    C.clean_p95 = p95([e for _, e, _ in clean])
    C.env = 2 * C.clean_p95
    row("none (clean run)", f"rc {rc}; p95 err {C.clean_p95:.2f} m over {len(clean)} poses; recovery envelope "
        f"2 x p95 = {C.env:.2f} m", rc == 0 and len(clean) > 0, p95_err_m=C.clean_p95)


def row_camera_dropout(at_frac):
    """Everything derived from the cameras stops for 5 s; the VO has lost track when they return.
    Passes when nothing is lost, the poses of the gap are within 3 sigma (the filter's covariance
    plus the dead-reckoning prior's) and the error returns to the envelope."""
    w0 = C.vo_t[0] + int((C.vo_t[-1] - C.vo_t[0]) * at_frac)
    w1 = w0 + 5_000_000
    out, first = [], True
    for t, ch, d in C.ev:
        if ch in CAMERA_CHANNELS and w0 <= t < w1:
            continue
        if ch == "VO_DELTA" and t >= w1 and first:
            m = vo_delta_t.decode(d)
            m.status = vo_delta_t.STATUS_LOST
            d, first = m.encode(), False
        out.append((t, ch, d))
    name = f"dropout_{int(at_frac * 100)}"
    write_log(os.path.join(A.work, name + ".lcm"), out)
    lockstep_row(name, os.path.join(A.work, name + ".lcm"), w0, w1,
                 f"camera dropout 5 s (at {int(at_frac * 100)} % of the run)", C.env, check_cov=True)


def row_pr_stall():
    """Place recognition stalls 5 s; VO goes on: the filter predicts on VO alone."""
    w0, w1 = C.mid, C.mid + 5_000_000
    write_log(os.path.join(A.work, "pr_stall.lcm"), [e for e in C.ev if not (e[1] == "PLACE_MATCH" and w0 <= e[0] < w1)])
    lockstep_row("pr_stall", os.path.join(A.work, "pr_stall.lcm"), w0, w1 + 1_000_000,
                 "place recognition stalled 5 s (VO on)", C.env, check_cov=True)


def row_vo_failed():
    """30 % of the VO frames report STATUS_LOST, all through the run."""
    out, failed = [], 0
    for t, ch, d in C.ev:
        if ch == "VO_DELTA" and C.rnd.random() < 0.3:
            m = vo_delta_t.decode(d)
            m.status = vo_delta_t.STATUS_LOST
            d = m.encode()
            failed += 1
        out.append((t, ch, d))
    write_log(os.path.join(A.work, "vo_fail.lcm"), out)
    rc, err, summ, rec, _ = run_chain("vo_fail", os.path.join(A.work, "vo_fail.lcm"))
    e = errors(*decode_run(rec)[:2])
    fp95 = p95([x for _, x, _ in e])
    cover = sum(x <= b for _, x, b in e) / max(1, len(e))
    lost = published(summ, "POSE_MCL") - recorded(rec, "POSE_MCL")
    row("30 % of VO frames failed", f"rc {rc}; {failed} of {len(C.vo_t)} LOST; p95 err {fp95:.2f} m (clean "
        f"{C.clean_p95:.2f}); within 3 sigma {cover:.3f}; lost {lost}", rc == 0 and lost == 0, p95_err_m=fp95,
        within_3sigma=cover, lost=lost)


def row_alias():
    alias = scenario("alias", "--pr-alias", "0.3")
    rc, err, summ, rec, _ = run_chain("alias", alias)
    e = errors(*decode_run(rec)[:2])
    ap95 = p95([x for _, x, _ in e])
    row("place recognition 30 % aliased", f"rc {rc}; p95 err {ap95:.2f} m (clean {C.clean_p95:.2f})", rc == 0,
        p95_err_m=ap95)


def row_kidnap():
    """The ground truth jumps 100 m at mid-run; recovery = the error back in the envelope."""
    kid_s = (C.mid - C.vo_t[0]) * 1e-6
    kid = scenario("kidnap", "--kidnap-at", f"{kid_s:.1f}", "--kidnap-m", "100")
    rc, err, summ, rec, _ = run_chain("kidnap", kid)
    e = errors(*decode_run(rec)[:2])
    rs = recovery_s(e, C.mid, C.env)
    row("kidnapping (100 m)", f"rc {rc}; recovered after {rs:.1f} s", rc == 0 and not math.isnan(rs), rs)


def row_stall():
    """The filter's step hangs 3 s in a real-time replay (threaded, wall clock, speed 1)."""
    rc, err, summ, rec, wall = run_chain("stall", C.base, lockstep=False, speed=1,
                                         extra=["--duration", "16", "--param", "modules.mcl.fault.stall_after_s=8",
                                                "--param", "modules.mcl.fault.stall_for_s=3"])
    poses, gt, stats = decode_run(rec)
    rep = [(t, dict(zip(m.counter_names, m.counter_values))) for t, m in stats.get("STATS_MCL", [])]
    pose_t = [t for t, ch, _ in read_log(rec) if ch == "POSE_MCL"]
    gaps = [(pose_t[i + 1] - pose_t[i], pose_t[i]) for i in range(len(pose_t) - 1)]
    gap, gap_at = max(gaps) if gaps else (0, 0)
    first = next((t for t, c in rep if t >= gap_at and c.get("watchdog_state") == 2), None)
    back = next((t for t, c in rep if t >= gap_at + gap and c.get("watchdog_state") == 0), None)
    vo_rx, vo_drop = received(summ, "VO_DELTA")
    lost = published(summ, "POSE_MCL") - recorded(rec, "POSE_MCL")
    e = errors(poses, gt)
    after = [x for t, x, _ in e if t > gap_at + gap]
    emax = max(after) if after else float("nan")
    rep_ms = (first - gap_at) / 1e3 if first else float("nan")
    rec_s = (back - gap_at - gap) / 1e6 if back else float("nan")
    ok = rc == 0 and lost == 0 and vo_drop == 0 and first is not None and rep_ms <= 1000 and back is not None
    row("a module (mcl) stalled 3 s", f"rc {rc}; POSE_MCL silent {gap / 1e6:.2f} s; STALLED on STATS_MCL after "
        f"{rep_ms:.0f} ms; ok again {rec_s:.2f} s after; VO_DELTA dropped {vo_drop} of {vo_rx} (fifo, all "
        f"applied after the stall); max err after {emax:.2f} m; lost {lost}", ok, rec_s, report_ms=rep_ms, lost=lost)


def row_burst():
    """The log replayed in real time at twice its speed."""
    rc, err, summ, rec, wall = run_chain("burst", C.base, lockstep=False, speed=2)
    vo_rx, vo_drop = received(summ, "VO_DELTA")
    pub = published(summ, "POSE_MCL")
    lost = pub - recorded(rec, "POSE_MCL")
    poses, gt, _ = decode_run(rec)
    e = errors(poses, gt)
    bp95 = p95([x for _, x, _ in e])
    row("bursts at 2x rate (replay --speed 2)", f"rc {rc}; VO_DELTA received {vo_rx}, dropped {vo_drop}; "
        f"p95 err {bp95:.2f} m (clean {C.clean_p95:.2f}); lost {lost}", rc == 0 and lost == 0, p95_err_m=bp95,
        drops=vo_drop, lost=lost)


def last_line(err):
    return err.strip().splitlines()[-1] if err.strip() else ""


def row_corrupt():
    """4 kB of garbage over the middle of the file."""
    raw = open(C.base, "rb").read()
    mid_b = len(raw) // 2
    bad = bytearray(raw)
    bad[mid_b:mid_b + 4096] = bytes(C.rnd.getrandbits(8) for _ in range(4096))
    open(os.path.join(A.work, "corrupt.lcm"), "wb").write(bytes(bad))
    rc, err, summ, rec, _ = run_chain("corrupt", os.path.join(A.work, "corrupt.lcm"))
    vo_rx, _ = received(summ, "VO_DELTA")
    lost = published(summ, "POSE_MCL") - recorded(rec, "POSE_MCL")
    msg = last_line(err)
    skipped = re.search(r"(\d+) damaged stretch", summ)
    row("corrupted log (4 kB garbage mid-file)", f"rc {rc}; '{msg[:90]}'; VO_DELTA received {vo_rx} of "
        f"{len(C.vo_t)}; lost {lost}", rc == 1 and lost == 0 and "error:" in msg and vo_rx > 0.9 * len(C.vo_t),
        lost=lost, damaged=int(skipped.group(1)) if skipped else -1)


def row_truncated():
    raw = open(C.base, "rb").read()
    open(os.path.join(A.work, "trunc.lcm"), "wb").write(raw[: int(len(raw) * 0.6) + 7])
    rc, err, summ, rec, _ = run_chain("trunc", os.path.join(A.work, "trunc.lcm"))
    vo_rx, _ = received(summ, "VO_DELTA")
    lost = published(summ, "POSE_MCL") - recorded(rec, "POSE_MCL")
    msg = last_line(err)
    row("truncated log (cut at 60 %)", f"rc {rc}; '{msg[:90]}'; VO_DELTA received {vo_rx}; lost {lost}",
        rc == 1 and lost == 0 and "error:" in msg and vo_rx > 0, lost=lost)


def row_wrong_type():
    """50 ground_truth_t messages on VO_DELTA."""
    gt_msgs = [d for _, ch, d in C.ev if ch == "GROUND_TRUTH"]
    out, k = [], 0
    for t, ch, d in C.ev:
        out.append((t, ch, d))
        if ch == "VO_DELTA" and k < 50 and len(out) % 7 == 0:
            out.append((t + 1, "VO_DELTA", gt_msgs[k]))
            k += 1
    write_log(os.path.join(A.work, "wrong_type.lcm"), out)
    rc, err, summ, rec, _ = run_chain("wrong_type", os.path.join(A.work, "wrong_type.lcm"))
    wrong = re.search(r"<- VO_DELTA .* wrong type (\d+)", summ)
    pub = published(summ, "POSE_MCL")
    msg = last_line(err)
    row(f"wrong type on a channel ({k} ground_truth_t on VO_DELTA)",
        f"rc {rc}; counted wrong type {wrong.group(1) if wrong else '?'}; POSE_MCL {pub} for {len(C.vo_t)} VO; "
        f"'{msg[:70]}'", rc == 1 and wrong is not None and int(wrong.group(1)) == k and pub == len(C.vo_t),
        wrong_type=int(wrong.group(1)) if wrong else -1)


ROW_FUNCS = [("camera dropout", lambda: row_camera_dropout(0.25)), ("camera dropout", lambda: row_camera_dropout(0.5)),
             ("place recognition stalled", row_pr_stall),
             ("VO frames failed", row_vo_failed), ("aliased", row_alias), ("kidnapping", row_kidnap),
             ("stalled 3 s", row_stall), ("bursts", row_burst), ("corrupted", row_corrupt),
             ("truncated", row_truncated), ("wrong type", row_wrong_type), ("NaN", lambda: nan_sweep())]


def main():
    os.makedirs(A.work, exist_ok=True)
    global CFG
    CFG = os.path.join(A.work, "chain.yaml")
    with open(CFG, "w") as f:
        f.write(f"""bus: {{url: "memq://", stats_period_s: 1.0}}
modules:
  landmarks:
    tracker: {{extra_motion_sigma_rel: 0.04}}
  mcl: {{osm: "{OSM}", filter: road}}
""")
    print(f"fault table: KITTI {A.seq}, {A.frames} frames, chain landmarks + mcl (work dir {A.work})", flush=True)
    C.base = scenario("clean")
    C.ev = read_log(C.base)
    C.vo_t = [t for t, ch, _ in C.ev if ch == "VO_DELTA"]
    C.mid = C.vo_t[0] + (C.vo_t[-1] - C.vo_t[0]) // 2
    C.rnd = random.Random(A.seed)
    row_clean()
    for key, fn in ROW_FUNCS:
        if wanted(key):
            fn()

    n_ok = sum(r["ok"] for r in ROWS)
    print()
    print(f"| fault | ok | recovery [s] | measured outcome |")
    print("| --- | --- | --- | --- |")
    print(f"|---|---|---|---|")
    for r in ROWS:
        rs = "" if math.isnan(r["recovery_s"]) else f"{r['recovery_s']:.1f}"
        print(f"| {r['fault']} | {'yes' if r['ok'] else 'NO'} | {rs} | {r['outcome']} |")
    print("RESULT " + json.dumps({"rows": len(ROWS), "ok": n_ok, "seq": A.seq, "frames": A.frames,
                                  "table": [{k: (None if isinstance(v, float) and math.isnan(v) else v)
                                             for k, v in r.items()} for r in ROWS]}))
    return 0 if n_ok == len(ROWS) else 1


# ---- NaN / Inf sweep ---------------------------------------------------------------------------

def numeric_fields(T):
    return [(n, t) for n, t in zip(T.__slots__, T.__typenames__) if t in ("float", "double")]


def poison(msg, field, value):
    v = getattr(msg, field)
    if isinstance(v, (list, tuple)):
        def fill(x):
            return [fill(y) for y in x] if isinstance(x, (list, tuple)) else value
        setattr(msg, field, fill(v))
    else:
        setattr(msg, field, value)


def write_cfg(name, modules_yaml):
    path = os.path.join(A.work, name + ".yaml")
    with open(path, "w") as f:
        f.write('bus: {url: "memq://", stats_period_s: 1.0}\nmodules:\n' + modules_yaml)
    return path


def non_empty(m):
    """True when every array field of the message holds at least one element."""
    return all(len(getattr(m, f)) > 0 for f, d in zip(m.__slots__, m.__dimensions__) if d is not None)


def poisoned_log(ch, T, events):
    """Each float/double field of T (every element of an array) set to NaN, +Inf and -Inf in
    turn: one poisoned copy per (field, value), each replacing a valid message of `ch` whose
    arrays are not empty, spread over the middle half of the run. Returns (path, cases)."""
    idx = [i for i, e in enumerate(events) if e[1] == ch and non_empty(T.decode(e[2]))]
    if not idx:
        die(f"no {ch} message with non-empty arrays to poison")
    cases = [(f, v) for f, _ in numeric_fields(T) for v in (float("nan"), float("inf"), float("-inf"))]
    out = list(events)
    stride = max(1, len(idx) // (2 * len(cases)))
    for k, (f, v) in enumerate(cases):
        i = idx[min(len(idx) - 1, len(idx) // 4 + k * stride)]
        m = T.decode(events[i][2])
        poison(m, f, v)
        out[i] = (events[i][0], ch, m.encode())
    path = os.path.join(A.work, f"nan_{ch.lower()}.lcm")
    write_log(path, out)
    return path, cases


def outputs_finite(rec, channels):
    from maploc import pose_smoothed_t
    types = {"POSE_MCL": pose_mcl_t, "POSE_SMOOTHED": pose_smoothed_t}
    for _, c, d in read_log(rec):
        if c in channels and c in types:
            m = types[c].decode(d)
            if not all(math.isfinite(x) for x in (m.x, m.y, m.heading_rad, *m.cov)):
                return False
    return True


def counted_problems(stats, base_stats, stats_channels):
    """What the poisoned messages added to the problem counters, over the same run without them."""
    counted = {}
    for sc in stats_channels:
        c, b = last_counters(stats, sc), last_counters(base_stats, sc)
        for k, v in c.items():
            if re.search(r"rejected|invalid|malformed|defaulted|bad|lost|nonfinite|skipped", k) and v - b.get(k, 0):
                counted[sc[6:].lower() + "." + k] = v - b.get(k, 0)
    return counted


def sweep_one(ch, T, events, cfg, stats_channels):
    """The poisoned log and the same log clean through the chain `cfg`, threaded at 4x (the
    STATS counters are recorded): the chain's own outputs stay finite, none is lost, none stops."""
    path, cases = poisoned_log(ch, T, events)
    name = f"nan_{ch.lower()}"
    clean = os.path.join(A.work, name + "_src.lcm")
    write_log(clean, events)
    global CFG
    saved, CFG = CFG, cfg
    try:
        base_rc, _, base_summ, base_rec, _ = run_chain(name + "_clean", clean, lockstep=False, speed=4)
        rc, err, summ, rec, _ = run_chain(name, path, lockstep=False, speed=4)
    finally:
        CFG = saved
    mine = [c for c in ("POSE_MCL", "POSE_SMOOTHED", "LANDMARK_TRACKS") if published(base_summ, c) > 0]
    outputs = {c: published(summ, c) for c in mine}
    finite = outputs_finite(rec, mine)
    counted = counted_problems(decode_run(rec)[2], decode_run(base_rec)[2], stats_channels)
    lost = sum(published(summ, c) - recorded(rec, c) for c in mine)
    ok = rc == 0 and base_rc == 0 and finite and lost == 0 and all(outputs[c] > 0 for c in mine)
    row(f"NaN/Inf in each numeric field of {T.__name__} ({len(cases)} messages on {ch})",
        f"rc {rc}; published {outputs}, all finite: {finite}; counted {counted or 'nothing'}; lost {lost}",
        ok, bad_messages=len(cases), counted=counted, lost=lost)


def nan_sweep():
    """Every input type with float/double fields (stereo_frame_t and pano_frame_t have none):
    vo_delta_t, place_match_t, landmark_obs_t into landmarks + mcl + graph from the scenario;
    landmark_tracks_t into mcl + graph and pose_mcl_t into graph from a recording of that chain."""
    from maploc import landmark_tracks_t
    full = write_cfg("nan_full", f"""  landmarks: {{tracker: {{extra_motion_sigma_rel: 0.04}}}}
  mcl: {{osm: "{OSM}", filter: road}}
  graph: {{optimize_hz: 2, osm: "{OSM}"}}
""")
    mcl_graph = write_cfg("nan_mcl_graph", f"""  mcl: {{osm: "{OSM}", filter: road}}
  graph: {{optimize_hz: 2, osm: "{OSM}"}}
""")
    graph = write_cfg("nan_graph", f"""  graph: {{optimize_hz: 2, osm: "{OSM}"}}
""")
    stats = ["STATS_MCL", "STATS_LANDMARKS", "STATS_GRAPH"]
    # With the simulated roadside features (data/sim_features), so that tracks are confirmed and
    # LANDMARK_TRACKS carry landmarks (the OSM extract has almost no point features near the drive).
    features = os.path.join(ROOT, "data", "sim_features", f"{A.seq}.csv")
    src = scenario("nan_features", "--features", features) if os.path.exists(features) else C.base
    ev = read_log(src)
    # The scenario, and the full chain's recording of it (lockstep) as the source of the derived types.
    for ch, T in (("VO_DELTA", vo_delta_t), ("PLACE_MATCH", place_match_t), ("LANDMARK_OBS", landmark_obs_t)):
        sweep_one(ch, T, ev, full, stats)
    global CFG
    saved, CFG = CFG, full
    try:
        _, _, _, rec, _ = run_chain("nan_full_clean", src)
    finally:
        CFG = saved
    chain_rec = [e for e in read_log(rec) if not e[1].startswith("STATS_") and e[1] != "CONFIG"]
    tracks_src = [e for e in chain_rec if e[1] not in ("POSE_MCL", "PARTICLES", "POSE_SMOOTHED", "MAP_UPDATE")]
    pose_src = [e for e in chain_rec if e[1] not in ("POSE_SMOOTHED", "MAP_UPDATE")]
    sweep_one("LANDMARK_TRACKS", landmark_tracks_t, tracks_src, mcl_graph, stats)
    sweep_one("POSE_MCL", pose_mcl_t, pose_src, graph, ["STATS_GRAPH"])


if __name__ == "__main__":
    sys.exit(main())
