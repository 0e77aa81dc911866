#!/usr/bin/env python3
"""One grid of `maploc eval` runs: drives x seeds x named conditions, with pass criteria.

A grid file (TOML, tools/sweep/*.toml) lists the drives and seeds, the conditions (each a named
set of `maploc eval` arguments, optionally per drive; mono is `--vo mono`) and the criteria. The
sweep runs every eval (-j N in parallel, default 1), prints one row per condition x drive with each
seed's figures and a pass/fail per criterion, then the aggregate criteria, and last a line
`RESULT {json}` with every run's RESULT figures.

Grid file:
  description = "..."
  drives = ["00", "05"]          # KITTI sequences
  seeds = [1, 2, 3]
  show = ["mean_m", "max_m"]     # optional: the RESULT keys the table prints per seed
  [criteria]                     # every run of every condition must meet these
  mean_m = "<= 2.0"              # "OP VALUE", OP one of <= < >= > == !=, VALUE a number/true/false
  max_m = { "00" = "<= 4.1", "05:2" = "<= 4.5" }   # per drive, or per drive:seed (tried first)
  [aggregate]                    # over all runs of a condition
  time_to_localize_s = "median <= 30"            # STAT OP VALUE, STAT: median mean max min p90
  [[condition]]
  name = "pr1_alias10"
  args = ["--pr-rate", "1", "--pr-alias", "0.1"]
  drive_args = { "00" = ["--unmap", "1000,300"] }  # optional, appended for that drive
  criteria = { mean_m = "<= 2.5" }                 # optional, replaces the grid's for that key

A criterion fails on a run whose key is missing or null (a metric the run could not compute), and
on a run that failed (non-zero exit, no RESULT line).

usage: tools/sweep/sweep.py GRID.toml [-j N] [--seeds 1,2] [--drives 00,05] [--conditions a,b]
                            [--maploc build/bin/maploc] [--work out/sweep] [--data DIR] [--dry-run]
Run it from the project root with the venv python (.venv/bin/python tools/sweep/sweep.py ...).
"""
import argparse
import concurrent.futures
import json
import math
import operator
import os
import statistics
import subprocess
import sys
import time
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OPS = {"<=": operator.le, "<": operator.lt, ">=": operator.ge, ">": operator.gt, "==": operator.eq,
       "!=": operator.ne}
STATS = {"median": statistics.median, "mean": statistics.fmean, "max": max, "min": min,
         "p90": lambda v: sorted(v)[min(len(v) - 1, math.ceil(0.9 * len(v)) - 1)]}


def die(msg, code=2):
    print("sweep: error: " + msg, file=sys.stderr)
    sys.exit(code)


def parse_value(text, where):
    t = text.strip()
    if t in ("true", "false"):
        return t == "true"
    try:
        return float(t)
    except ValueError:
        die(f"{where}: '{text}' is not a number, true or false")


def parse_test(spec, where, with_stat=False):
    """'<= 2.0' -> (op, value); with_stat: 'median <= 30' -> (stat, op, value)."""
    if not isinstance(spec, str):
        die(f"{where}: expected a string like '<= 2.0', got {spec!r}")
    parts = spec.split()
    stat = None
    if with_stat:
        if len(parts) != 3 or parts[0] not in STATS:
            die(f"{where}: '{spec}': expected 'STAT OP VALUE', STAT one of {', '.join(STATS)}")
        stat, parts = parts[0], parts[1:]
    if len(parts) != 2 or parts[0] not in OPS:
        die(f"{where}: '{spec}': expected 'OP VALUE', OP one of {' '.join(OPS)}")
    return stat, parts[0], parse_value(parts[1], where)


def load_grid(path):
    try:
        with open(path, "rb") as f:
            g = tomllib.load(f)
    except OSError as e:
        die(f"{path}: {e.strerror}")
    except tomllib.TOMLDecodeError as e:
        die(f"{path}: not valid TOML: {e}")
    known = {"description", "drives", "seeds", "show", "criteria", "aggregate", "condition"}
    for k in g:
        if k not in known:
            die(f"{path}: unknown key '{k}' (expected one of {', '.join(sorted(known))})")
    for k in ("drives", "seeds", "condition"):
        if not g.get(k):
            die(f"{path}: '{k}' is missing or empty")
    g.setdefault("show", ["mean_m", "max_m", "time_to_localize_s"])
    g.setdefault("criteria", {})
    g.setdefault("aggregate", {})
    names = set()
    for i, c in enumerate(g["condition"]):
        where = f"{path}: condition {i + 1}"
        for k in c:
            if k not in ("name", "args", "drive_args", "criteria", "aggregate"):
                die(f"{where}: unknown key '{k}' (expected name, args, drive_args, criteria, aggregate)")
        if not c.get("name"):
            die(f"{where}: 'name' is missing")
        if c["name"] in names:
            die(f"{where}: name '{c['name']}' is used twice")
        names.add(c["name"])
        if not all(isinstance(a, str) for a in c.get("args", [])):
            die(f"{where}: 'args' must be a list of strings")
    return g


def criteria_of(grid, cond, seq, seed=None):
    """{key: (op, value)} for a run of cond on drive seq (seed None: the drive's, for the header)."""
    merged = dict(grid["criteria"])
    merged.update(cond.get("criteria", {}))
    out = {}
    for key, spec in merged.items():
        if isinstance(spec, dict):
            k = f"{seq}:{seed}" if seed is not None and f"{seq}:{seed}" in spec else seq
            if k not in spec:
                if seed is None and any(x.startswith(seq + ":") for x in spec):
                    spec = next(v for x, v in spec.items() if x.startswith(seq + ":"))
                else:
                    continue
            else:
                spec = spec[k]
        _, op, val = parse_test(spec, f"criteria.{key}")
        out[key] = (op, val)
    return out


def check(result, key, op, val):
    if result is None:
        return False
    v = result.get(key)
    if v is None:
        return False
    if isinstance(val, bool):
        return OPS[op](bool(v), val)
    return OPS[op](float(v), val)


def run_one(job, maploc, dry_run):
    cmd = [maploc, "eval", "--seq", job["seq"], "--seed", str(job["seed"]), "--no-png",
           "--out", job["out"]] + job["data"] + job["args"]
    job["cmd"] = " ".join(cmd)
    if dry_run:
        print(job["cmd"])
        return job
    t0 = time.time()
    p = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    job["wall_s"] = round(time.time() - t0, 1)
    job["rc"] = p.returncode
    os.makedirs(job["out"], exist_ok=True)
    with open(os.path.join(job["out"], "eval.log"), "w") as f:
        f.write(p.stdout + p.stderr)
    lines = [l for l in p.stdout.splitlines() if l.startswith("RESULT {")]
    job["result"] = json.loads(lines[-1][len("RESULT "):]) if lines and p.returncode == 0 else None
    if job["result"] is None:
        err = (p.stderr.strip().splitlines() or ["(no output)"])[-1]
        job["error"] = err
        print(f"sweep: {job['cond']} {job['seq']} seed {job['seed']}: failed (exit {p.returncode}): {err}",
              file=sys.stderr)
    return job


def fmt(v):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return f"{v:.2f}" if abs(v) < 1000 else f"{v:.0f}"
    return str(v)


def make_jobs(conds, drives, seeds, work, data):
    """Every eval of the grid."""
    jobs = []
    for c in conds:
        for seq in drives:
            for seed in seeds:
                args = list(c.get("args", [])) + list(c.get("drive_args", {}).get(seq, []))
                out = os.path.join(work, c["name"], f"{seq}_seed{seed}")
                jobs.append({"cond": c["name"], "seq": seq, "seed": seed, "args": args, "out": out,
                             "data": ["--data", data] if data else []})
    return jobs


def print_rows(g, conds, drives, seeds, done):
    """One row per condition x drive: each seed's figures, pass/fail per criterion."""
    rows, all_pass = [], True
    crit_keys = []
    for c in conds:
        for seq in drives:
            for k in criteria_of(g, c, seq):
                if k not in crit_keys:
                    crit_keys.append(k)
    head = f"{'condition':<22s} {'drive':<5s} " + " ".join(f"{k:>{max(12, 6 * len(seeds))}s}" for k in g["show"])
    head += " | " + " ".join(f"{k[:14]:>14s}" for k in crit_keys)
    print(f"\n  per seed ({'/'.join(str(s) for s in seeds)}); a criterion passes when every seed meets it\n")
    print(head)
    for c in conds:
        for seq in drives:
            runs = [j for j in done if j["cond"] == c["name"] and j["seq"] == seq]
            crit = criteria_of(g, c, seq)
            passes = {k: all(check(j["result"], k, *criteria_of(g, c, seq, j["seed"])[k]) for j in runs) for k in crit}
            row_ok = all(passes.values()) and all(j["result"] is not None for j in runs)
            all_pass = all_pass and row_ok
            line = f"{c['name']:<22s} {seq:<5s} "
            line += " ".join(f"{'/'.join(fmt((j['result'] or {}).get(k)) for j in runs):>{max(12, 6 * len(seeds))}s}"
                             for k in g["show"])
            line += " | " + " ".join(f"{('ok' if passes[k] else 'FAIL') + ' ' + crit[k][0] + fmt(crit[k][1]) if k in crit else '':>14s}"
                                     for k in crit_keys)
            print(line)
            rows.append({"condition": c["name"], "seq": seq, "pass": row_ok,
                         "criteria": {k: {"test": f"{crit[k][0]} {crit[k][1]}", "pass": passes[k]} for k in crit}})
    return rows, all_pass


def print_aggregates(g, conds, done):
    """The aggregate criteria of each condition over its runs."""
    all_pass = True
    aggregates = []
    for c in conds:
        agg = dict(g["aggregate"])
        agg.update(c.get("aggregate", {}))
        for key, spec in agg.items():
            stat, op, val = parse_test(spec, f"aggregate.{key}", with_stat=True)
            runs = [j for j in done if j["cond"] == c["name"]]
            vals = [float(j["result"][key]) if j["result"] and j["result"].get(key) is not None else math.inf for j in runs]
            got = STATS[stat](vals) if vals else math.nan
            ok = OPS[op](got, val)
            all_pass = all_pass and ok
            aggregates.append({"condition": c["name"], "key": key, "test": spec,
                               "value": got if math.isfinite(got) else None, "pass": ok})
            print(f"  {c['name']}: {stat} {key} over {len(vals)} runs = {fmt(got)} ({'ok' if ok else 'FAIL'} {op} {fmt(val)})")
    return aggregates, all_pass


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("grid")
    ap.add_argument("-j", type=int, default=1, help="evals in parallel (default 1)")
    ap.add_argument("--seeds", help="only these seeds (comma separated)")
    ap.add_argument("--drives", help="only these drives (comma separated)")
    ap.add_argument("--conditions", help="only these conditions (comma separated)")
    ap.add_argument("--maploc", default=os.path.join(os.environ.get("MAPLOC_BUILD_DIR", os.path.join(ROOT, "build")),
                                                     "bin", "maploc"))
    ap.add_argument("--work", default=os.path.join(ROOT, "out", "sweep"), help="eval output folders")
    ap.add_argument("--data", help="data folder (maploc eval --data; default ../shared/data)")
    ap.add_argument("--dry-run", action="store_true", help="print the eval commands only")
    a = ap.parse_args()
    g = load_grid(a.grid)
    grid_name = os.path.splitext(os.path.basename(a.grid))[0]
    if not os.path.isfile(a.maploc):
        die(f"{a.maploc}: no maploc binary (build first: scripts/build, or --maploc PATH)")
    data = a.data or os.path.join(ROOT, "..", "shared", "data")
    if not os.path.isdir(os.path.join(data, "kitti_odometry_ground_truth")):
        die(f"{data}: no KITTI data (kitti_odometry_ground_truth/); the sweep needs ../shared/data or --data DIR")
    seeds = [int(s) for s in a.seeds.split(",")] if a.seeds else g["seeds"]
    drives = a.drives.split(",") if a.drives else g["drives"]
    conds = g["condition"]
    if a.conditions:
        want = a.conditions.split(",")
        missing = [w for w in want if w not in {c["name"] for c in conds}]
        if missing:
            die(f"{a.grid}: no condition {', '.join(missing)}")
        conds = [c for c in conds if c["name"] in want]
    jobs = make_jobs(conds, drives, seeds, os.path.join(a.work, grid_name), a.data)
    print(f"sweep {a.grid}: {len(conds)} conditions x {len(drives)} drives x {len(seeds)} seeds "
          f"= {len(jobs)} evals, -j {a.j}" + (f"; {g['description']}" if g.get("description") else ""), flush=True)
    t0 = time.time()
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, a.j)) as ex:
        done = list(ex.map(lambda j: run_one(j, a.maploc, a.dry_run), jobs))
    if a.dry_run:
        return 0
    rows, all_pass = print_rows(g, conds, drives, seeds, done)
    aggregates, agg_pass = print_aggregates(g, conds, done)
    all_pass = all_pass and agg_pass
    failed = sum(1 for j in done if j["result"] is None)
    print(f"\n  {len(done)} evals in {time.time() - t0:.0f} s ({failed} failed); outputs in {os.path.join(a.work, grid_name)}; "
          f"{'all criteria pass' if all_pass else 'some criteria FAIL'}")
    res = {"grid": a.grid, "evals": len(done), "failed_evals": failed, "pass": all_pass, "rows": rows,
           "aggregates": aggregates,
           "runs": [{"condition": j["cond"], "seq": j["seq"], "seed": j["seed"], "args": j["args"],
                     "rc": j.get("rc"), "result": j["result"]} for j in done]}
    print("RESULT " + json.dumps(res, allow_nan=False, default=str))
    return 0 if all_pass else 1


if __name__ == "__main__":
    sys.exit(main())
