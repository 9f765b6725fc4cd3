"""A sweep as a job against the same sweep answered synchronously: posts a sweep of N points of the
worked instance (P(r1 | r1, s1, H) from 0 to 0.6, exact co-design) to the first BASE_URL's
/v1/sweep, then submits it as a job to that replica (the others share its store and claim its
tasks), waits for it to end, and prints both wall-clock times, their ratio, and whether the job's
points are the synchronous answer's (every field but the times). With STREAMS (default 0) the job
is submitted a second time with that many event streams open on it (spread over the replicas,
each read to its final event), and both job times are printed with their ratio.

Usage: python3 sweep.py N BASE_URL [BASE_URL...]   (STREAMS=200 in the environment for streams)
Bounded: three submissions, and at most 600 s of waiting for each.
"""

import json
import os
import sys
import threading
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



def follow(url, finals, i):
    """Reads the event stream at `url` to its end; records the last event's name."""
    last = None
    with urllib.request.urlopen(url, timeout=600) as r:
        for line in r:
            if line.startswith(b"event: "):
                last = line[7:].strip().decode()
    finals[i] = last


def as_job(streams):
    """The sweep as a job with `streams` event streams open on it: its time and the job."""
    started = time.monotonic()
    job = call(bases[0] + "/v1/jobs", json.dumps({"kind": "sweep", "request": request}).encode())
    finals = [None] * streams
    followers = [threading.Thread(target=follow, daemon=True,
                                  args=(f"{bases[i % len(bases)]}/v1/jobs/{job['id']}/events", finals, i))
                 for i in range(streams)]
    for t in followers:
        t.start()
    deadline = started + 600
    while job["state"] not in ("succeeded", "failed", "cancelled"):
        assert time.monotonic() < deadline, f"the sweep job did not end within 600 s: {job['progress']}"
        time.sleep(0.05)
        job = call(f"{bases[0]}/v1/jobs/{job['id']}")
    job_s = time.monotonic() - started
    for t in followers:
        t.join(timeout=30)
    assert job["state"] == "succeeded", job
    unheard = sum(1 for f in finals if f != "succeeded")
    assert unheard == 0, f"{unheard} of {streams} streams did not end with the final event: {set(finals)}"
    return job_s, job


job_s, job = as_job(0)
same = untimed(job["result"]["points"]) == untimed(sync["points"])
print(f"{n} points on {len(bases)} replica(s): synchronous {sync_s:.2f} s, as a job {job_s:.2f} s "
      f"({job_s / sync_s:.2f}x) in {job['tasks']['total']} tasks; same points: {same}")
assert same, "the job's points differ from the synchronous sweep's"
streams = int(os.environ.get("STREAMS", "0"))
if streams:
    followed_s, _ = as_job(streams)
    print(f"{n} points on {len(bases)} replica(s) with {streams} event streams open: as a job {followed_s:.2f} s "
          f"against {job_s:.2f} s without ({followed_s / job_s:.2f}x); every stream ended with the final event")
