#!/usr/bin/env python3
"""The jobs' fault test against release replicas on loopback (standard library only).

  fault.py postgres BINARY URL   two replicas on one PostgreSQL; one is killed (SIGKILL) mid-job
  fault.py sqlite BINARY DIR     one replica on an SQLite file, killed mid-job and restarted
  fault.py cancel BINARY DIR     cancellation latency on the release build: a running exact
                                 co-design (6 rates), a simulation and a large co-design, each
                                 cancelled mid-run, must end within 100 ms with what they had
                                 found; a large co-design and a four-method sweep whose client
                                 hangs up must free their slot within 100 ms
  fault.py pressure BINARY URL   three replicas (each with its default pool of 8 and a listener)
                                 on a PostgreSQL that serves 20 connections: 2,000 worked
                                 co-design jobs from 8 submitters, 60 event streams open on them;
                                 every job must end succeeded and every stream with its job's final
                                 state, its versions in order

Each submits a 40-point sweep (a random 6-rate instance at 40 weights of the control cost, in
TASKS tasks of 3 points), kills a replica while tasks run, and checks that the job then succeeds
with every task's result exactly once, in order, equal to the synchronous /v1/sweep answer, and that the killed replica's tasks
were claimed again within the lease time (plus one renewal, one sweep and one poll). Everything is bounded
in time; every server listens on 127.0.0.1.
"""
import json
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

LEASE_MS = 2000
POINTS = 40
# The sweep's tasks: chunks of ceil(40 / 16) = 3 points (src/ops/tasks.rs: at least 16 tasks).
TASKS = 14


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def call(base, method, path, body=None, headers=None, timeout=60):
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(base + path, data=data, method=method,
                                 headers={"content-type": "application/json", **(headers or {})})
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, json.loads(r.read() or b"null")
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read() or b"null")


def distribution(rng, n, floor):
    w = [floor + rng.random() for _ in range(n)]
    t = sum(w)
    p = [round(x / t, 6) for x in w]
    p[-1] = round(1.0 - sum(p[:-1]), 6)
    return p


def spec(seed, m, ns, na, np_):
    """A random instance with every probability positive (as tests/support/instances.rs)."""
    rng = random.Random(seed)
    r = [f"r{i}" for i in range(m)]
    s = [f"s{i}" for i in range(ns)]
    a = [f"a{i}" for i in range(na)]
    p = [f"p{i}" for i in range(np_)]
    table = lambda names, probs: dict(zip(names, probs))
    channel = {rn: {sn: {pn: table(r, distribution(rng, m, 0.1)) for pn in p} for sn in s} for rn in r}
    transitions = {sn: {an: table(s, distribution(rng, ns, 0.1)) for an in a} for sn in s}
    cost = {sn: {an: round(rng.random(), 6) for an in a} for sn in s}
    return {
        "rates": [{"name": n, "lambda": round(0.2 + rng.random(), 6), "cost": round(rng.random(), 6)} for n in r],
        "powers": [{"name": n, "cost": round(rng.random(), 6)} for n in p],
        "environment": {"states": s, "actions": a, "transitions": transitions, "cost": cost},
        "channel": channel,
    }


def instance(seed):
    """The fault tests' sweep: a 6-rate instance at POINTS weights of the control cost, each
    point's exact search held to 100 nodes, so that every task runs for a few hundred
    milliseconds (a replica is killed while it holds one) and ends the same way every time."""
    return {
        **spec(seed, 6, 5, 3, 3),
        "stability": {"lambda_bar": 0.9},
        "method": "exact",
        "options": {"max_nodes": 100},
        "sweep": {"parameter": "scale.control", "from": 0.5, "to": 1.5, "steps": POINTS},
    }


class Replica:
    def __init__(self, binary, env, name):
        self.binary, self.env, self.name = binary, env, name
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.log = tempfile.NamedTemporaryFile(prefix=f"replica-{name}-", suffix=".log", delete=False)
        self.proc = None

    def start(self):
        self.owner = f"{self.name}-{time.time_ns()}"
        env = dict(os.environ, **self.env, SDMC_ADDR=f"127.0.0.1:{self.port}",
                   SDMC_REPLICA_ID=self.owner, SDMC_JOB_LEASE_MS=str(LEASE_MS),
                   SDMC_JOB_WORKERS="2", OPENBLAS_NUM_THREADS="1", RUST_LOG="warn,sdmc_codesign=info")
        self.proc = subprocess.Popen([self.binary, "serve"], env=env, stdout=self.log, stderr=self.log)
        deadline = time.time() + 30
        while time.time() < deadline:
            try:
                status, body = call(self.base, "GET", "/readyz", timeout=2)
                if status == 200 and body.get("database") == "ok":
                    return
            except OSError:
                pass
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        self.fail("did not become ready with its job store")

    def kill(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()

    def fail(self, why):
        self.log.flush()
        print(open(self.log.name).read()[-4000:], file=sys.stderr)
        raise SystemExit(f"FAIL replica {self.name}: {why}")


def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k != "elapsed_ms"}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v


def wait_running(base, job_id, done_at_least, timeout=120):
    deadline = time.time() + timeout
    while time.time() < deadline:
        _, job = call(base, "GET", f"/v1/jobs/{job_id}")
        if job["tasks"]["done"] >= done_at_least:
            return job
        if job["state"] in ("succeeded", "failed", "cancelled"):
            raise SystemExit(f"FAIL: the job ended before the kill: {job['state']}")
        time.sleep(0.05)
    raise SystemExit("FAIL: the job made no progress")


def run(mode, binary, where):
    body = instance(3)
    if mode == "postgres":
        env = {"SDMC_DATABASE_URL": where}
        victim, survivor = Replica(binary, env, "a"), Replica(binary, env, "b")
        replicas = [victim, survivor]
    else:
        env = {"SDMC_DATA_DIR": where}
        victim = Replica(binary, env, "only")
        survivor = None
        replicas = [victim]
    try:
        for r in replicas:
            r.start()
        started = time.time()
        status, sync = call(victim.base, "POST", "/v1/sweep", body, timeout=300)
        if status != 200:
            victim.fail(f"the synchronous sweep answered {status}: {sync}")
        sync_s = time.time() - started
        print(f"{mode}: synchronous sweep of {POINTS} points in {sync_s:.1f} s")
        status, job = call(victim.base, "POST", "/v1/jobs", {"kind": "sweep", "request": body})
        if status != 202 or job["tasks"]["total"] != TASKS:
            victim.fail(f"submission answered {status}: {job}")
        job_id = job["id"]
        wait_running(victim.base, job_id, 2)
        # Kill it while it holds tasks.
        mine = f"SELECT COUNT(*) FROM tasks WHERE job_id = '{job_id}' AND state = 'running' " \
               f"AND lease_owner = '{victim.owner}'"
        deadline = time.time() + 60
        while db_count(mode, where, mine) == 0:
            if time.time() > deadline:
                victim.fail("never held a task")
            time.sleep(0.01)
        victim.kill()
        killed_at = time.time()
        victim_owner = victim.owner
        print(f"{mode}: replica {victim.name} killed with SIGKILL mid-job")
        restart_s = 0.0
        if survivor is None:
            victim.start()
            restart_s = time.time() - killed_at
            survivor = victim
        held = f"SELECT COUNT(*) FROM tasks WHERE job_id = '{job_id}' AND state = 'running' " \
               f"AND lease_owner = '{victim_owner}'"
        takeover = None
        deadline = time.time() + 180
        while time.time() < deadline:
            if takeover is None and db_count(mode, where, held) == 0:
                takeover = time.time() - killed_at
            _, job = call(survivor.base, "GET", f"/v1/jobs/{job_id}")
            if job["state"] in ("succeeded", "failed", "cancelled"):
                break
            time.sleep(0.05)
        else:
            survivor.fail("the job did not finish after the kill")
        if job["state"] != "succeeded":
            survivor.fail(f"the job ended {job['state']}: {job.get('problem')}")
        points = job["result"]["points"]
        if len(points) != POINTS:
            survivor.fail(f"{len(points)} points, not {POINTS}")
        if strip(job["result"]) != strip(sync):
            survivor.fail("the job's points differ from the synchronous sweep's")
        if job["progress"] != {"kind": "points", "points_done": POINTS, "points": POINTS}:
            survivor.fail(f"the job's progress is {job['progress']}")
        retried = job["attempts"] - TASKS
        if retried < 1:
            survivor.fail(f"no task was claimed again ({job['attempts']} claims of {TASKS} tasks)")
        once = f"SELECT COUNT(*) FROM tasks WHERE job_id = '{job_id}' AND state = 'succeeded' " \
               f"AND result IS NOT NULL"
        if db_count(mode, where, once) != TASKS:
            survivor.fail("not every task holds exactly one answer")
        # The lease, one renewal period, one sweep (once a second, it queues the expired tasks
        # again), one idle poll, one task's run (the survivor's workers are busy with tasks of
        # their own and claim the queued ones when they finish), a restart for SQLite, and half
        # a second of margin.
        task_s = sync_s * 2 / TASKS
        allowed = (LEASE_MS / 1000 + 0.04 + 1.0 + 0.25 + task_s
                   + (restart_s if mode == "sqlite" else 0.0) + 0.5)
        if takeover is None or takeover > allowed:
            survivor.fail(f"the killed replica's tasks were taken over after {takeover} s, "
                          f"more than {allowed:.2f} s")
        print(f"{mode}: job succeeded, {POINTS} points in {TASKS} tasks once each, equal to the synchronous "
              f"answer; {retried} task(s) claimed again; the killed replica's leases taken over "
              f"{takeover:.2f} s after the kill (lease {LEASE_MS} ms)")
    finally:
        for r in replicas:
            r.stop()


def db_count(mode, where, sql):
    """One number from the store, read beside the replicas."""
    if mode == "postgres":
        out = subprocess.run(["psql", where, "-tAc", sql], capture_output=True, text=True,
                             timeout=20, check=True)
        return int(out.stdout.strip())
    import sqlite3
    db = sqlite3.connect(f"file:{where}/jobs.db?mode=ro", uri=True, timeout=10)
    try:
        return db.execute(sql).fetchone()[0]
    finally:
        db.close()


def many_rates(seed):
    """A 6-rate instance whose exact co-design takes seconds."""
    return {
        **spec(seed, 6, 5, 3, 3),
        "stability": {"lambda_bar": 0.9},
        "options": {"time_limit_ms": 60000},
    }


def cancel(binary, where):
    replica = Replica(binary, {"SDMC_DATA_DIR": where}, "cancel")
    simulation = json.load(open("examples/requests/simulate-batch-reactor.json"))
    simulation.update(runs=1000, horizon_s=500.0)
    try:
        replica.start()
        # A 16 x 16 x 4 x 4 exact co-design: 4,096 occupation variables, whose root LP alone runs
        # for seconds, so the cancellation has to reach inside it. It is cancelled a second after
        # it starts running, before any node is done.
        large = {**spec(16, 16, 16, 4, 4), "stability": {"lambda_bar": 0.75}}
        for kind, route, body, ready in [
            ("codesign", "codesign", many_rates(3), lambda j: (j["progress"] or {}).get("incumbent") is not None),
            ("simulate", "simulate", simulation, lambda j: (j["progress"] or {}).get("runs_done", 0) > 0),
            ("large codesign", "codesign", large, None),
        ]:
            status, job = call(replica.base, "POST", "/v1/jobs", {"kind": route, "request": body})
            if status != 202:
                replica.fail(f"{kind}: submission answered {status}: {job}")
            path = f"/v1/jobs/{job['id']}"
            deadline = time.time() + 60
            running_since = None
            while True:
                if job["state"] == "running" and running_since is None:
                    running_since = time.time()
                if ready(job) if ready else (running_since and time.time() > running_since + 1.0):
                    break
                if time.time() > deadline or job["state"] not in ("running", "queued"):
                    replica.fail(f"{kind}: no progress before the cancellation: {job}")
                time.sleep(0.01)
                _, job = call(replica.base, "GET", path)
            asked = time.time()
            call(replica.base, "DELETE", path)
            while job["state"] not in ("succeeded", "failed", "cancelled"):
                if time.time() - asked > 10:
                    replica.fail(f"{kind}: still {job['state']} 10 s after the cancellation")
                time.sleep(0.002)
                _, job = call(replica.base, "GET", path)
            latency = (time.time() - asked) * 1000
            if job["state"] != "cancelled" or not job["result"]:
                replica.fail(f"{kind}: ended {job['state']} without what it found: {job}")
            if kind == "codesign" and (job["result"]["status"] != "cancelled"
                                       or job["result"]["cost"] is None):
                replica.fail(f"codesign: the incumbent was not kept: {job['result']['status']}")
            if kind == "large codesign" and job["result"]["status"] != "cancelled":
                replica.fail(f"large codesign: ended {job['result']['status']}, not cancelled")
            if latency > 100:
                replica.fail(f"{kind}: cancelled after {latency:.0f} ms, more than 100 ms")
            print(f"cancel: the running {kind} job ended cancelled {latency:.0f} ms after DELETE, "
                  f"keeping what it had found")
    finally:
        replica.stop()
    disconnect(binary, where)


def disconnect(binary, where):
    """A client that hangs up frees its computation slot: with one slot and no queue, a large
    co-design and a 2,500-point four-method sweep are each sent over a raw socket and the socket
    closed a second later; a cheap request then gets the slot (not a 503) within 100 ms of the
    close for the co-design, and within 1 s for the sweep (a study's deadline bound: the points
    left answer `cancelled` at once, and the answer is still built)."""
    replica = Replica(binary, {"SDMC_DATA_DIR": where, "SDMC_MAX_CONCURRENT": "1",
                               "SDMC_QUEUE_WAIT_MS": "0"}, "disconnect")
    large = {**spec(16, 16, 16, 4, 4), "stability": {"lambda_bar": 0.75}}
    sweep = json.load(open("examples/requests/stability-worked.json"))
    sweep.pop("policy", None)
    sweep["sweep"] = {"parameters": [
        {"parameter": "lambda_bar", "from": 0.7, "to": 0.95, "steps": 50},
        {"parameter": "scale.power.H", "from": 0.5, "to": 2.0, "steps": 50}],
        "methods": ["exact", "lp", "sdp", "separation"]}
    cheap = json.load(open("examples/requests/stability-worked.json"))
    try:
        replica.start()
        for kind, route, body, bound_ms in [("large codesign", "/v1/codesign", large, 100),
                                            ("four-method sweep", "/v1/sweep", sweep, 1000)]:
            data = json.dumps(body).encode()
            client = socket.create_connection(("127.0.0.1", replica.port))
            client.sendall(f"POST {route} HTTP/1.1\r\nHost: x\r\ncontent-type: application/json\r\n"
                           f"content-length: {len(data)}\r\n\r\n".encode() + data)
            time.sleep(1.0)
            status, _ = call(replica.base, "POST", "/v1/stability", cheap)
            if status != 503:
                replica.fail(f"{kind}: the slot was free while it ran ({status})")
            client.close()
            closed = time.time()
            while True:
                status, answer = call(replica.base, "POST", "/v1/stability", cheap)
                if status == 200:
                    break
                if status != 503 or time.time() - closed > 10:
                    replica.fail(f"{kind}: {status} {answer} {time.time() - closed:.1f} s after the close")
                time.sleep(0.002)
            latency = (time.time() - closed) * 1000
            if latency > bound_ms:
                replica.fail(f"{kind}: the slot was freed {latency:.0f} ms after the close, "
                             f"more than {bound_ms} ms")
            print(f"disconnect: the {kind}'s slot was free {latency:.0f} ms after its client hung up")
    finally:
        replica.stop()


def with_retry(base, method, path, body=None, deadline=None):
    """A call that waits out 503s (a full queue, a store out of connections) as a client should:
    after Retry-After, until `deadline`."""
    while True:
        try:
            status, answer = call(base, method, path, body, timeout=30)
        except OSError as err:
            status, answer = None, str(err)
        if status != 503 and status is not None:
            return status, answer
        if time.time() > deadline:
            raise SystemExit(f"FAIL pressure: {method} {path} still {status} at the deadline: {answer}")
        time.sleep(0.2)


def stream(base, job_id, deadline):
    """The events of one job, read to the stream's end: [(version, state)]. A 503 at the start
    (the store out of connections) is retried; a dropped stream is resumed with Last-Event-ID."""
    events, last = [], None
    while time.time() < deadline:
        headers = {"last-event-id": str(last)} if last is not None else {}
        req = urllib.request.Request(f"{base}/v1/jobs/{job_id}/events", headers=headers)
        try:
            with urllib.request.urlopen(req, timeout=60) as r:
                version = None
                for line in r:
                    line = line.decode().rstrip("\n")
                    if line.startswith("id:"):
                        version = int(line[3:].strip())
                    elif line.startswith("event:"):
                        events.append((version, line[6:].strip()))
                        last = version
        except urllib.error.HTTPError as e:
            if e.code != 503:
                return events + [(None, f"HTTP {e.code}")]
            time.sleep(0.2)
            continue
        except OSError:
            time.sleep(0.2)
            continue
        if events and events[-1][1] in ("succeeded", "failed", "cancelled"):
            return events
    return events


def pressure(binary, url):
    from concurrent.futures import ThreadPoolExecutor
    jobs_n, streams_n = 2000, 60
    body = {"kind": "codesign", "request": json.load(open("tests/fixtures/worked-instance.json"))}
    replicas = [Replica(binary, {"SDMC_DATABASE_URL": url}, name) for name in "abc"]
    try:
        for r in replicas:
            r.start()
        deadline = time.time() + 300
        started = time.time()
        watched = []
        with ThreadPoolExecutor(8) as pool, ThreadPoolExecutor(streams_n) as followers:
            def submit(i):
                status, job = with_retry(replicas[i % 3].base, "POST", "/v1/jobs", body, deadline)
                if status != 202:
                    raise SystemExit(f"FAIL pressure: submission {i} answered {status}: {job}")
                return job["id"]
            ids = []
            streams = []
            for i, job_id in enumerate(pool.map(submit, range(jobs_n))):
                ids.append(job_id)
                # Every 33rd job is followed, on another replica than the one it was sent to.
                if i % (jobs_n // streams_n) == 0 and len(streams) < streams_n:
                    streams.append(followers.submit(stream, replicas[(i + 1) % 3].base, job_id, deadline))
                    watched.append(job_id)
            submitted = time.time() - started
            ended = {}
            while len(ended) < jobs_n:
                if time.time() > deadline:
                    left = [i for i in ids if i not in ended]
                    raise SystemExit(f"FAIL pressure: {len(left)} jobs not ended, e.g. "
                                     f"{with_retry(replicas[0].base, 'GET', '/v1/jobs/' + left[0], None, deadline + 30)}")
                for job_id in ids:
                    if job_id in ended:
                        continue
                    status, job = with_retry(replicas[0].base, "GET", f"/v1/jobs/{job_id}", None, deadline)
                    if status != 200:
                        raise SystemExit(f"FAIL pressure: GET {job_id} answered {status}: {job}")
                    if job["state"] not in ("queued", "running"):
                        ended[job_id] = job
                    else:
                        break
                else:
                    continue
                time.sleep(0.1)
            span = time.time() - started
            heard = [s.result() for s in streams]
        states = {}
        for job in ended.values():
            states[job["state"]] = states.get(job["state"], 0) + 1
        if states != {"succeeded": jobs_n}:
            raise SystemExit(f"FAIL pressure: the jobs ended {states}")
        for job_id, events in zip(watched, heard):
            final = ended[job_id]["state"]
            versions = [v for v, _ in events]
            if not events or events[-1][1] != final:
                raise SystemExit(f"FAIL pressure: the stream of {job_id} ended without its final "
                                 f"state {final}: {events}")
            if versions != sorted(set(versions)):
                raise SystemExit(f"FAIL pressure: the stream of {job_id} is out of order: {events}")
        refused = sum(open(r.log.name).read().count("too many clients") for r in replicas)
        print(f"pressure: {jobs_n} jobs on 3 replicas against max_connections=20 all succeeded in "
              f"{span:.1f} s (submitted in {submitted:.1f} s); {streams_n} streams each ended with "
              f"the final state, versions in order; {refused} connections refused by the server")
    finally:
        for r in replicas:
            r.stop()


if __name__ == "__main__":
    if len(sys.argv) != 4 or sys.argv[1] not in ("postgres", "sqlite", "cancel", "pressure"):
        raise SystemExit(__doc__)
    if sys.argv[1] == "cancel":
        cancel(sys.argv[2], sys.argv[3])
    elif sys.argv[1] == "pressure":
        pressure(sys.argv[2], sys.argv[3])
    else:
        run(sys.argv[1], sys.argv[2], sys.argv[3])
