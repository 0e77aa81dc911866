# tools/: converters, replay, monitor, evaluation and benchmarks (linked into `maploc`).
