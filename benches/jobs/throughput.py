"""Jobs done per second: submits N worked co-design jobs from 8 threads to each BASE_URL in turn
(replicas sharing one store), waits for every one to end, and prints jobs/s from the first
acceptance to the last end (the store's own timestamps) and the ms the job path adds to each.

Usage: python3 throughput.py N BASE_URL [BASE_URL...]
Bounded: at most N submissions, and at most 600 s of waiting.
"""

import json
import sys
import time
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

n, bases = int(sys.argv[1]), sys.argv[2:]
root = Path(__file__).resolve().parents[2]
body = json.dumps({"kind": "codesign", "request": json.loads((root / "tests/fixtures/worked-instance.json").read_text())}).encode()


def call(url, data=None):
    req = urllib.request.Request(url, data=data, headers={"content-type": "application/json"})
    with urllib.request.urlopen(req, timeout=60) as r:
        return json.load(r)


def submit(i):
    return bases[i % len(bases)], call(bases[i % len(bases)] + "/v1/jobs", body)["id"]


started = time.monotonic()
with ThreadPoolExecutor(8) as pool:
    ids = list(pool.map(submit, range(n)))
submitted = time.monotonic() - started
deadline = time.monotonic() + 600
pending = list(ids)
jobs = {}
while pending:
    assert time.monotonic() < deadline, f"{len(pending)} jobs did not end within 600 s"
    still = []
    with ThreadPoolExecutor(8) as pool:
        for (base, id_), job in zip(pending, pool.map(lambda b: call(f"{b[0]}/v1/jobs/{b[1]}"), pending)):
            if job["state"] in ("succeeded", "failed", "cancelled"):
                jobs[id_] = job
            else:
                still.append((base, id_))
    pending = still
    if pending:
        time.sleep(0.2)
states = {}
for job in jobs.values():
    states[job["state"]] = states.get(job["state"], 0) + 1
assert states == {"succeeded": n}, states


def ms(stamp):
    from datetime import datetime
    return datetime.fromisoformat(stamp.replace("Z", "+00:00")).timestamp() * 1000


first = min(ms(j["created_at"]) for j in jobs.values())
last = max(ms(j["finished_at"]) for j in jobs.values())
solve = sum(j["result"]["solver"]["elapsed_ms"] for j in jobs.values()) / n
span = (last - first) / 1000
print(f"{n} jobs in {span:.2f} s: {n / span:.0f} jobs/s; submitted in {submitted:.2f} s; "
      f"solve {solve:.2f} ms per job, the job path adds {span * 1000 / n - solve:.2f} ms per job")
