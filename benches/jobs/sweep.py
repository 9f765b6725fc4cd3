"""A sweep as a job against the same sweep answered synchronously: posts a sweep of N points of the
worked instance (P(r1 | r1, s1, H) from 0 to 0.6, exact co-design) to the first BASE_URL's
/v1/sweep, then submits it as a job to that replica (the others share its store and claim its
tasks), waits for it to end, and prints both wall-clock times, their ratio, and whether the job's
points are the synchronous answer's (every field but the times).

Usage: python3 sweep.py N BASE_URL [BASE_URL...]
Bounded: two submissions, and at most 600 s of waiting.
"""

import json
import sys
import time
import urllib.request
from pathlib import Path

n, bases = int(sys.argv[1]), sys.argv[2:]
root = Path(__file__).resolve().parents[2]
request = json.loads((root / "tests/fixtures/worked-instance.json").read_text())
request["sweep"] = {
    "parameter": "/channel/r1/s1/H/r1",
    "complement": "r2",
    "from": 0.0,
    "to": 0.6,
    "steps": n,
}


def call(url, data=None):
    req = urllib.request.Request(url, data=data, headers={"content-type": "application/json"})
    with urllib.request.urlopen(req, timeout=600) as r:
        return json.load(r)


def untimed(points):
    for p in points:
        for r in p["results"]:
            r.pop("elapsed_ms", None)
    return points


started = time.monotonic()
sync = call(bases[0] + "/v1/sweep", json.dumps(request).encode())
sync_s = time.monotonic() - started

started = time.monotonic()
job = call(bases[0] + "/v1/jobs", json.dumps({"kind": "sweep", "request": request}).encode())
deadline = started + 600
while job["state"] not in ("succeeded", "failed", "cancelled"):
    assert time.monotonic() < deadline, f"the sweep job did not end within 600 s: {job['progress']}"
    time.sleep(0.05)
    job = call(f"{bases[0]}/v1/jobs/{job['id']}")
job_s = time.monotonic() - started
assert job["state"] == "succeeded", job
same = untimed(job["result"]["points"]) == untimed(sync["points"])
print(f"{n} points on {len(bases)} replica(s): synchronous {sync_s:.2f} s, as a job {job_s:.2f} s "
      f"({job_s / sync_s:.2f}x) in {job['tasks']['total']} tasks; same points: {same}")
assert same, "the job's points differ from the synchronous sweep's"
