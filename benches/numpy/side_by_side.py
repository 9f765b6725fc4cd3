"""The service's Monte Carlo against the numpy reference on one workload, in one run.

usage: side_by_side.py BASE_URL [REPEATS]

Posts the batch reactor (examples/requests/simulate-batch-reactor.json, T = 1 ms: 10,000
transmissions, 1000 runs) to BASE_URL/v1/simulate, times it against benches/numpy/montecarlo.py
on the same workload, and prints the median of each, their ratio and the two answers' summaries
side by side (they agree in distribution; the random streams differ).
"""

import json
import pathlib
import statistics
import sys
import time
import urllib.request

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import montecarlo  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
RUNS, INTERVAL_S, SEED = 1000, 0.001, 0


def service(base, body):
    request = urllib.request.Request(
        base + "/v1/simulate",
        data=json.dumps(body).encode(),
        headers={"Content-Type": "application/json"},
    )
    start = time.perf_counter()
    with urllib.request.urlopen(request, timeout=600) as reply:
        answer = json.load(reply)
    return time.perf_counter() - start, answer


def main():
    base = sys.argv[1]
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    body = json.loads((ROOT / "examples/requests/simulate-batch-reactor.json").read_text())
    body.update(runs=RUNS, interval_s=INTERVAL_S, seed=SEED)
    service(base, body)  # warm up
    ours = [service(base, body) for _ in range(repeats)]
    theirs = []
    for _ in range(max(1, repeats // 2)):
        start = time.perf_counter()
        reference = montecarlo.simulate(body, RUNS, INTERVAL_S, SEED)
        theirs.append(time.perf_counter() - start)
    answer = ours[-1][1]
    if any(a["diverged_runs"] != answer["diverged_runs"] for _, a in ours):
        sys.exit("the service answered differently to the same seed")
    t_ours = statistics.median(t for t, _ in ours)
    t_theirs = statistics.median(theirs)
    print(f"workload: batch reactor, {RUNS} runs x {round(body['horizon_s'] / INTERVAL_S)} "
          f"transmissions, i.i.d. rates {body['rate_law']['iid']}")
    print(f"service (POST /v1/simulate, median of {len(ours)}): {t_ours * 1e3:.1f} ms")
    print(f"numpy reference (median of {len(theirs)}): {t_theirs * 1e3:.1f} ms")
    print(f"ratio: {t_theirs / t_ours:.1f}x")
    rows = [
        ("diverged runs", answer["diverged_runs"], reference["diverged_runs"]),
        ("final ||x|| median", answer["final_norm"]["median"], reference["final_norm_median"]),
        ("P(r1) observed", answer["empirical"]["rate_frequency"]["r1"],
         reference["rate_frequency"]["r1"]),
        ("box exponent", answer["box_exponent"]["empirical"], reference["box_exponent"]),
        ("box contained x", answer["box_contained_state"], reference["contained"]),
    ]
    for name, a, b in rows:
        print(f"  {name:20} service {a!s:24} numpy {b!s:24}")


if __name__ == "__main__":
    main()
