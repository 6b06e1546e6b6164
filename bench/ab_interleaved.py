#!/usr/bin/python3
"""A/B of two builds of one Google Benchmark program, runs interleaved (A, B, A, B, ...) so that
the load of a shared machine falls on both alike. Prints, per benchmark, the median and the least
CPU time of each build over the rounds and the ratio B/A of the medians, and the counters of the
last run of each (evaluations and the like, which must not differ unless the change says so).

Usage: bench/ab_interleaved.py A_BINARY B_BINARY [--rounds N] [-- BENCHMARK ARGS...]
  e.g. bench/ab_interleaved.py ../base/build/bench/bench_peer build/bench/bench_peer --rounds 6 \
         -- --benchmark_min_time=0.2
"""
import json, os, statistics, subprocess, sys, tempfile


def run(binary, args):
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    try:
        subprocess.run([binary, *args, "--benchmark_out=" + out, "--benchmark_out_format=json"],
                       check=True, stdout=subprocess.DEVNULL)
        with open(out) as f:
            return json.load(f)["benchmarks"]
    finally:
        os.unlink(out)


def main():
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    rounds = 5
    if "--rounds" in argv:
        i = argv.index("--rounds")
        rounds = int(argv[i + 1])
        del argv[i:i + 2]
    a, b = argv
    cpu = {"A": {}, "B": {}}
    last = {"A": {}, "B": {}}
    order = []
    for _ in range(rounds):
        for tag, binary in (("A", a), ("B", b)):
            for bm in run(binary, extra):
                if bm.get("run_type") == "aggregate" or bm.get("error_occurred"):
                    continue
                name = bm["name"]
                if name not in order:
                    order.append(name)
                # Per iteration, in microseconds.
                scale = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}[bm["time_unit"]]
                cpu[tag].setdefault(name, []).append(bm["cpu_time"] * scale)
                last[tag][name] = bm
    skip = {"name", "family_index", "per_family_instance_index", "run_name", "run_type", "repetitions",
            "repetition_index", "threads", "iterations", "real_time", "cpu_time", "time_unit", "label"}
    print(f"{'benchmark':40s} {'A median':>10s} {'A min':>10s} {'B median':>10s} {'B min':>10s} {'B/A':>6s}  (CPU us, {rounds} rounds)")
    for name in order:
        ma, mb = statistics.median(cpu["A"][name]), statistics.median(cpu["B"][name])
        print(f"{name:40s} {ma:10.1f} {min(cpu['A'][name]):10.1f} {mb:10.1f} {min(cpu['B'][name]):10.1f} {mb / ma:6.3f}  "
              + last["B"][name].get("label", ""))
        for key in sorted(set(last["A"][name]) - skip):
            va, vb = last["A"][name].get(key), last["B"][name].get(key)
            if va != vb:
                print(f"    {key}: A {va} B {vb}")


if __name__ == "__main__":
    main()
