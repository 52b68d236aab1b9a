#!/usr/bin/env python3
"""One short run of a benchmark binary, as a test (bench/CMakeLists.txt adds one per binary).

    smoke.py BINARY FILTER OUT.json [COUNTER>=VALUE | COUNTER<=VALUE | COUNTER==VALUE] ...

Runs the rows FILTER selects, once each at a tiny minimum time, and fails when no row ran, when any
row stopped with an error (the benchmarks call SkipWithError when a backend or peer disagrees with its
reference), or when a named agreement counter is missing from every row or out of bounds in any.
"""
import json
import re
import subprocess
import sys


def main(argv):
    if len(argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    binary, pattern, out = argv[1:4]
    checks = []
    for spec in argv[4:]:
        m = re.fullmatch(r"([A-Za-z_0-9]+)(>=|<=|==)(-?[0-9.eE+-]+)", spec)
        if not m:
            print(f"smoke.py: '{spec}' is not COUNTER>=VALUE, COUNTER<=VALUE or COUNTER==VALUE", file=sys.stderr)
            return 2
        checks.append((m.group(1), m.group(2), float(m.group(3))))
    run = subprocess.run([binary, f"--benchmark_filter={pattern}", "--benchmark_min_time=0.01",
                          "--benchmark_format=console", f"--benchmark_out={out}", "--benchmark_out_format=json"])
    if run.returncode != 0:
        print(f"FAIL: {binary} exited with {run.returncode}")
        return 1
    with open(out) as f:
        rows = json.load(f)["benchmarks"]
    failures = []
    if not rows:
        failures.append(f"the filter '{pattern}' selected no benchmark")
    for r in rows:
        if r.get("error_occurred"):
            failures.append(f"{r['name']}: {r.get('error_message', 'error')}")
    ops = {">=": lambda a, b: a >= b, "<=": lambda a, b: a <= b, "==": lambda a, b: a == b}
    # The counters of each run (aggregates such as the coefficient of variation carry them transformed).
    runs = [r for r in rows if r.get("run_type", "iteration") == "iteration" or r.get("aggregate_name") in ("mean", "median")]
    for name, op, value in checks:
        seen = [r for r in runs if name in r]
        if not seen:
            failures.append(f"no row reports the counter '{name}'")
        for r in seen:
            if not ops[op](r[name], value):
                failures.append(f"{r['name']}: {name} = {r[name]} is not {op} {value}")
    for f in failures:
        print(f"FAIL: {f}")
    if failures:
        return 1
    print(f"smoke: {len(rows)} rows of {binary.rsplit('/', 1)[-1]} ran, checks held: {' '.join(argv[4:]) or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
