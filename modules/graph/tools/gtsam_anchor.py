#!/usr/bin/env python3
"""GTSAM's Levenberg-Marquardt on a 2-D g2o pose graph: the reference `maploc bench graph --anchor-gtsam` runs.

Optional and out of tree: `<venv>/bin/pip install gtsam==4.3.0` (the project does not require it).

Usage: gtsam_anchor.py [--repeats N] [--init file|lago] [--ours SOLVED.g2o] FILE   -> one JSON line on stdout
       gtsam_anchor.py --check              -> {"gtsam": VERSION} when the module imports

The graph is VERTEX_SE2 / EDGE_SE2 (information matrix, upper triangle) as BetweenFactorPose2 with
noiseModel.Gaussian.Information, plus a prior on the first vertex to fix the gauge. chi2 is the
project's, sum e^T Omega e over the file's edges with e = (x, y, theta) of measured^-1 * xi^-1 * xj
(g2o's edge error), the prior left out. GTSAM minimises its own error, in which the pip build's Pose2
local coordinates are Logmap, not (x, y, theta): it is printed as chi2_gtsam_local (2 x error(), the
prior left out); the two agree to second order in the residuals, so closely at an optimum.
With --ours (another solver's result for FILE, as g2o vertices) GTSAM's own cost is also evaluated
there (ours_chi2_gtsam_local): where the residuals are large the two costs have different minimisers,
and each solver should be lowest in its own cost.
A file with landmarks (VERTEX_XY, EDGE_SE2_XY) or other tags is reported as skipped: GTSAM's
Python bindings have no factor for a landmark position in the frame of a pose.

Start (--init): `file` (default) starts from the file's values; `lago` from gtsam.lago.initialize (LAGO,
Carlone et al. 2014, from the measurements only: orientations on the graph, then positions), along the
odometric path when every pose k has an edge to pose k + 1 (GTSAM's odometric-path option needs it), else
on GTSAM's spanning tree. The solver's own linear initialisation is the same method, so `bench graph`
compares like with like: LAGO + LM on both sides, or LM from the file's values on both sides.

time_ms is the initialisation (lago only), LevenbergMarquardtOptimizer's construction (initial
linearisation) and optimize(), the median of the repeats (init_ms: the initialisation's median);
reading the file and building the graph are not timed. Default parameters. cpu_ms is the same span in
CPU time of the process (all its threads; under `taskset -c 1` they share the one core), which a
loaded machine disturbs less than the wall time.
Exit status: 0 with a JSON line (also for a skipped file), 2 for a bad file, 3 when gtsam is missing.
"""
import argparse
import importlib.metadata
import json
import os
import statistics
import sys
import time

PIP_LINE = "pip install gtsam==4.3.0"


def import_gtsam():
    try:
        import gtsam  # noqa: PLC0415 (optional dependency, imported on use)
    except ImportError as e:
        sys.stderr.write(f"python module gtsam not found ({e}); install it with: {sys.executable} -m {PIP_LINE}\n")
        sys.exit(3)
    return gtsam


def read_g2o(path):
    """(vertices {id: (x, y, theta)}, edges [(i, j, (dx, dy, dth), info 3x3 rows)], unsupported tags)."""
    vertices, edges, other = {}, [], set()
    with open(path, encoding="ascii") as f:
        for line in f:
            t = line.split()
            if not t:
                continue
            if t[0] == "VERTEX_SE2":
                vertices[int(t[1])] = tuple(float(v) for v in t[2:5])
            elif t[0] == "EDGE_SE2":
                i, j = int(t[1]), int(t[2])
                z = tuple(float(v) for v in t[3:6])
                a11, a12, a13, a22, a23, a33 = (float(v) for v in t[6:12])
                info = [[a11, a12, a13], [a12, a22, a23], [a13, a23, a33]]
                edges.append((i, j, z, info))
            else:
                other.add(t[0])
    return vertices, edges, sorted(other)


def build(gtsam, vertices, edges):
    import numpy as np  # noqa: PLC0415 (comes with gtsam)

    graph = gtsam.NonlinearFactorGraph()
    for i, j, z, info in edges:
        noise = gtsam.noiseModel.Gaussian.Information(np.array(info))
        graph.add(gtsam.BetweenFactorPose2(i, j, gtsam.Pose2(*z), noise))
    num_file_factors = graph.size()
    first = min(vertices)
    # Any prior strength gives the same file chi2 at the optimum (chi2 is invariant to a global
    # SE(2) motion); it only removes the gauge freedom.
    prior = gtsam.noiseModel.Isotropic.Sigma(3, 1e-3)
    graph.add(gtsam.PriorFactorPose2(first, gtsam.Pose2(*vertices[first]), prior))
    values = gtsam.Values()
    for k, v in vertices.items():
        values.insert(k, gtsam.Pose2(*v))
    return graph, values, num_file_factors


def chi2(gtsam, edges, values):
    """sum e^T Omega e, e = (x, y, theta) of measured^-1 * xi^-1 * xj: the project's (g2o's) edge error."""
    import numpy as np  # noqa: PLC0415 (comes with gtsam)

    total = 0.0
    for i, j, z, info in edges:
        r = gtsam.Pose2(*z).between(values.atPose2(i).between(values.atPose2(j)))
        e = np.array([r.x(), r.y(), r.theta()])
        total += float(e @ np.array(info) @ e)
    return total


def consecutive_odometry(vertices, edges):
    """True when every vertex k but the last has an edge to vertex k + 1 (GTSAM's odometric path)."""
    ids = sorted(vertices)
    if ids != list(range(ids[0], ids[0] + len(ids))):
        return False
    pairs = {(i, j) for i, j, _, _ in edges}
    return all((k, k + 1) in pairs for k in ids[:-1])


def run(path, repeats, init, ours=None):
    gtsam = import_gtsam()
    name = os.path.basename(path)
    if not path.endswith(".g2o"):
        return {"file": name, "skipped": "not a g2o file"}
    vertices, edges, other = read_g2o(path)
    if other:
        return {"file": name, "skipped": "tags " + ", ".join(other) + " (only VERTEX_SE2 / EDGE_SE2)"}
    if not vertices or not edges:
        sys.stderr.write(f"{path}: no VERTEX_SE2 / EDGE_SE2 lines\n")
        sys.exit(2)
    graph, initial, n = build(gtsam, vertices, edges)
    odometric = consecutive_odometry(vertices, edges)
    times, cpu_times, init_times, result, start, iterations = [], [], [], None, initial, 0
    for _ in range(repeats):
        c0 = time.process_time()
        t0 = time.perf_counter()
        if init == "lago":
            start = gtsam.lago.initialize(graph, odometric)
        t1 = time.perf_counter()
        optimizer = gtsam.LevenbergMarquardtOptimizer(graph, start, gtsam.LevenbergMarquardtParams())
        result = optimizer.optimize()
        times.append((time.perf_counter() - t0) * 1e3)
        cpu_times.append((time.process_time() - c0) * 1e3)
        init_times.append((t1 - t0) * 1e3)
        iterations = optimizer.iterations()
    out = {
        "file": name,
        "poses": len(vertices),
        "edges": len(edges),
        "init": init if init == "file" else ("lago (odometric path)" if odometric else "lago (spanning tree)"),
        "time_ms": statistics.median(times),
        "cpu_ms": statistics.median(cpu_times),
        "init_ms": statistics.median(init_times),
        "iterations": iterations,
        "chi2_initial": chi2(gtsam, edges, initial),
        "chi2_start": chi2(gtsam, edges, start),
        "chi2": chi2(gtsam, edges, result),
        "chi2_gtsam_local": 2.0 * graph.error(result) - 2.0 * graph.at(n).error(result),
        "gtsam": importlib.metadata.version("gtsam"),
    }
    if ours:
        solved, _, _ = read_g2o(ours)
        if set(solved) != set(vertices):
            sys.stderr.write(f"{ours}: its VERTEX_SE2 ids are not those of {path}\n")
            sys.exit(2)
        values = gtsam.Values()
        for k, v in solved.items():
            values.insert(k, gtsam.Pose2(*v))
        out["ours_chi2_gtsam_local"] = 2.0 * graph.error(values) - 2.0 * graph.at(n).error(values)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("file", nargs="?")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--init", choices=("file", "lago"), default="file", help="start of the LM solve")
    p.add_argument("--ours", help="g2o file with another solver's result: GTSAM's cost there too")
    p.add_argument("--check", action="store_true", help="only check that gtsam imports")
    a = p.parse_args()
    if a.check:
        import_gtsam()
        print(json.dumps({"gtsam": importlib.metadata.version("gtsam")}))
        return
    if not a.file or a.repeats < 1:
        p.error("FILE and --repeats >= 1 are required")
    if not os.path.isfile(a.file):
        sys.stderr.write(f"{a.file}: no such file\n")
        sys.exit(2)
    if a.ours and not os.path.isfile(a.ours):
        sys.stderr.write(f"{a.ours}: no such file\n")
        sys.exit(2)
    print(json.dumps(run(a.file, a.repeats, a.init, a.ours)))


if __name__ == "__main__":
    main()
