#!/usr/bin/env python3
"""Splits a filter's position error into its along-track and cross-track parts.

Reads the folders `maploc eval --out DIR` wrote (gt.tum and <filter>.tum, one pose per step at
the same times) and, for each, prints the mean |along|, mean |cross| and mean signed cross error
(positive: the estimate lies left of the true track) over the frames from the time to localise
on (the RESULT line of the folder's eval.log, as sweep.py writes it; --from-s otherwise), then
`RESULT {json}`. The track direction at a frame is that of the ground truth's last step; frames
where the vehicle moved < 5 cm are left out (no direction).

  .venv/bin/python tools/sweep/along_cross.py out/sweep/sparse_pr/pr0.1_alias10/09_seed*
  .venv/bin/python tools/sweep/along_cross.py --self-test

Exit 0, 2 on a missing or malformed file (named in the message).
"""
import argparse
import json
import math
import os
import sys
import tempfile


class InputError(Exception):
    pass


def read_tum(path):
    """{time rounded to the ms: (x, y)} of a TUM file (t x y z qx qy qz qw)."""
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file (expected the TUM output of maploc eval --out)")
    poses = {}
    with open(path) as f:
        for n, line in enumerate(f, 1):
            if not line.strip() or line.startswith("#"):
                continue
            v = line.split()
            try:
                if len(v) < 3:
                    raise ValueError
                poses[round(float(v[0]), 3)] = (float(v[1]), float(v[2]))
            except ValueError:
                raise InputError(f"{path}:{n}: expected 't x y z qx qy qz qw', got {line.strip()!r}")
    return poses


def localised_from(folder):
    """time_to_localize_s of the folder's eval.log RESULT line, None without one."""
    log = os.path.join(folder, "eval.log")
    if not os.path.isfile(log):
        return None
    with open(log) as f:
        for line in f:
            if line.startswith("RESULT "):
                try:
                    return json.loads(line[len("RESULT "):]).get("time_to_localize_s")
                except json.JSONDecodeError:
                    raise InputError(f"{log}: malformed RESULT line")
    return None


def decompose(gt, est, from_s):
    """Mean |along|, mean |cross|, mean signed cross and the frame count."""
    ts = sorted(gt)
    sa = sc = ss = 0.0
    n = 0
    for prev, t in zip(ts, ts[1:]):
        if t < from_s or t not in est:
            continue
        (gx, gy), (px, py) = gt[t], gt[prev]
        if math.hypot(gx - px, gy - py) < 0.05:
            continue
        h = math.atan2(gy - py, gx - px)
        ex, ey = est[t][0] - gx, est[t][1] - gy
        along = ex * math.cos(h) + ey * math.sin(h)
        cross = -ex * math.sin(h) + ey * math.cos(h)
        sa += abs(along)
        sc += abs(cross)
        ss += cross
        n += 1
    if n == 0:
        return None
    return sa / n, sc / n, ss / n, n


def self_test():
    """An arc of radius 50 m driven at 1 m per step; the estimate 1.0 m ahead and 0.5 m to the
    right of each true pose (along the chord's direction). The decomposition must return them to
    within the chord-versus-tangent angle (half a step's turn, 0.01 rad: < 0.02 m)."""
    gt, est = {}, {}
    r = 50.0
    for k in range(200):
        a = k / r
        t = round(0.1 * k, 3)
        gt[t] = (r * math.sin(a), r * (1 - math.cos(a)))
        # direction of the last chord
        h = (k - 0.5) / r
        ahead, left = 1.0, -0.5
        est[t] = (gt[t][0] + ahead * math.cos(h) - left * math.sin(h), gt[t][1] + ahead * math.sin(h) + left * math.cos(h))
    with tempfile.TemporaryDirectory() as d:
        for name, poses in (("gt", gt), ("road", est)):
            with open(os.path.join(d, name + ".tum"), "w") as f:
                for t, (x, y) in sorted(poses.items()):
                    f.write(f"{t:.6f} {x:.6f} {y:.6f} 0 0 0 0 1\n")
        with open(os.path.join(d, "eval.log"), "w") as f:
            f.write('RESULT {"time_to_localize_s": 5.0}\n')
        along, cross, signed, n = decompose(read_tum(os.path.join(d, "gt.tum")), read_tum(os.path.join(d, "road.tum")),
                                            localised_from(d))
    ok = abs(along - 1.0) < 0.02 and abs(cross - 0.5) < 0.02 and abs(signed + 0.5) < 0.02 and n == 150
    print(f"self-test: along {along:.4f} (1.0), cross {cross:.4f} (0.5), signed {signed:+.4f} (-0.5), frames {n} (150):",
          "ok" if ok else "FAIL")
    return 0 if ok else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folders", nargs="*", help="maploc eval --out folders")
    ap.add_argument("--filter", default="road", help="the filter's TUM file name (default road)")
    ap.add_argument("--from-s", type=float, default=None,
                    help="count frames from this time [s] (default: the time to localise of eval.log, else 0)")
    ap.add_argument("--self-test", action="store_true", help="check the decomposition on a synthetic arc")
    a = ap.parse_args()
    if a.self_test:
        return self_test()
    if not a.folders:
        ap.error("give at least one eval output folder (or --self-test)")
    rows = []
    try:
        for d in a.folders:
            gt = read_tum(os.path.join(d, "gt.tum"))
            est = read_tum(os.path.join(d, a.filter + ".tum"))
            start = a.from_s if a.from_s is not None else (localised_from(d) or 0.0)
            r = decompose(gt, est, start)
            if r is None:
                raise InputError(f"{d}: no frame of {a.filter}.tum at or after {start} s shares a time with gt.tum")
            rows.append({"folder": d, "from_s": start, "along_mean_m": r[0], "cross_mean_m": r[1],
                         "cross_signed_mean_m": r[2], "frames": r[3]})
    except InputError as e:
        print(f"along_cross: error: {e}", file=sys.stderr)
        return 2
    print(f"{'folder':60s} {'from_s':>7s} {'along_m':>8s} {'cross_m':>8s} {'signed_m':>9s} {'frames':>7s}")
    for r in rows:
        print(f"{r['folder'][-60:]:60s} {r['from_s']:7.1f} {r['along_mean_m']:8.2f} {r['cross_mean_m']:8.2f} "
              f"{r['cross_signed_mean_m']:+9.2f} {r['frames']:7d}")
    print("RESULT " + json.dumps({"rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
