"""Jobs done per second: submits about N worked co-design jobs with wrk (benches/jobs/submit.lua,
2 threads x 4 connections to each BASE_URL, replicas sharing one store), waits for every one to
end, and prints jobs/s from the first acceptance to the last end (the store's own timestamps)
and the ms the job path adds to each.

The client stays out of the way of what it measures: wrk submits (in C, on keep-alive
connections); while the jobs run, only the store's counts are read (`/metrics`, every 50 ms);
the jobs are listed once, after the last has ended, to check their states and take their
timestamps. wrk may have one request in flight per connection when it is stopped, so a few more
than N jobs may be stored: all of them are counted.

Usage: python3 throughput.py N BASE_URL [BASE_URL...]
Bounded: wrk runs at most 120 s, and the jobs are waited for at most 600 s.
"""

import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from datetime import datetime
from pathlib import Path

n, bases = int(sys.argv[1]), sys.argv[2:]
here = Path(__file__).resolve().parent
root = here.parents[1]
body = {"kind": "codesign", "request": json.loads((root / "tests/fixtures/worked-instance.json").read_text())}


def get(url):
    with urllib.request.urlopen(url, timeout=60) as r:
        return r.read()


def counts():
    text = get(bases[0] + "/metrics").decode()
    return {s: int(c) for s, c in re.findall(r'^sdmc_jobs\{state="(\w+)"\} (\d+)', text, re.M)}


with tempfile.NamedTemporaryFile("w", suffix=".json") as f:
    json.dump(body, f)
    f.flush()
    env = dict(os.environ, JOBS_BODY=f.name, JOBS_PER_THREAD=str(-(-n // (2 * len(bases)))))
    started = time.monotonic()
    wrks = [subprocess.Popen(["wrk", "-t2", "-c4", "-d120s", "-s", str(here / "submit.lua"), base + "/v1/jobs"],
                             env=env, stdout=subprocess.PIPE, text=True) for base in bases]
    while sum(counts().values()) < n and all(w.poll() is None for w in wrks):
        assert time.monotonic() < started + 120, "the jobs were not submitted within 120 s"
        time.sleep(0.05)
    for w in wrks:
        w.send_signal(signal.SIGINT)
    outputs = [w.communicate(timeout=30)[0] for w in wrks]
submitted = time.monotonic() - started
refused = sum(int(re.search(r"refused (\d+)", out).group(1)) for out in outputs)
assert refused == 0, f"{refused} submissions were refused: {outputs}"
deadline = time.monotonic() + 600
while (c := counts()).get("queued", 0) + c.get("running", 0) > 0:
    assert time.monotonic() < deadline, "the jobs did not end within 600 s"
    time.sleep(0.05)
jobs, cursor = [], None
while True:
    page = json.loads(get(bases[0] + "/v1/jobs?limit=100" + (f"&cursor={cursor}" if cursor else "")))
    jobs += page["jobs"]
    cursor = page.get("next_cursor")
    if not cursor:
        break
states = {}
for job in jobs:
    states[job["state"]] = states.get(job["state"], 0) + 1
assert len(jobs) >= n and states == {"succeeded": len(jobs)}, states


def ms(stamp):
    return datetime.fromisoformat(stamp.replace("Z", "+00:00")).timestamp() * 1000


first = min(ms(j["created_at"]) for j in jobs)
last = max(ms(j["finished_at"]) for j in jobs)
solve = sum(j["result"]["solver"]["elapsed_ms"] for j in jobs) / len(jobs)
span = (last - first) / 1000
running = sorted(ms(j["finished_at"]) - ms(j["started_at"]) for j in jobs)
print(f"{len(jobs)} jobs in {span:.2f} s: {len(jobs) / span:.0f} jobs/s; submitted in {submitted:.2f} s; "
      f"solve {solve:.2f} ms per job, the job path adds {span * 1000 / len(jobs) - solve:.2f} ms per job; "
      f"claimed to ended {running[len(running) // 2]:.1f} ms (median), {running[len(running) * 9 // 10]:.1f} ms (p90)")
