"""A planning script's view of the service through a client generated from openapi/openapi.json
by openapi-python-client: typed request and answer models, every answer also checked at run
time against its schema (contract.py).

    openapi-python-client generate --path openapi/openapi.json --meta none --output-path gen/client
    python clients/python/example.py http://localhost:8080 gen

Usage: python example.py BASE_URL CLIENT_PARENT_DIR
"""

import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
base, client_parent = sys.argv[1], sys.argv[2]
sys.path.insert(0, client_parent)
sys.path.insert(0, str(HERE))

from contract import Contract  # noqa: E402
from client import Client, models  # noqa: E402
from client.api.analysis import mati  # noqa: E402
from client.api.codesign import codesign_handler  # noqa: E402
from client.api.jobs import get_job, submit_job  # noqa: E402
from client.api.studies import sweep_handler  # noqa: E402

WORKED_COST = 1.5023280
ENDED = {"succeeded", "failed", "cancelled"}


def load(path):
    return json.loads((ROOT / path).read_text())


def ok(what):
    print(f"ok   {what}")


def follow(client, job):
    """Polls a job until it has ended (at most 60 s); the answers parse into its kind's model."""
    deadline = time.monotonic() + 60
    while job.state.value not in ENDED:
        assert time.monotonic() < deadline, f"job {job.id} did not end within 60 s"
        time.sleep(0.05)
        job = get_job.sync(job.id, client=client)
    return job


contract = Contract(ROOT / "openapi/openapi.json")
worked = models.CodesignRequest.from_dict(load("tests/fixtures/worked-instance.json"))
with Client(base_url=base, timeout=120.0, httpx_args={"event_hooks": {"response": [contract.check]}}) as client:
    design = codesign_handler.sync(client=client, body=worked)
    assert isinstance(design, models.CodesignResponse), type(design)
    assert design.status == models.StatusDto.OPTIMAL
    assert isinstance(design.cost, float) and abs(design.cost - WORKED_COST) < 5e-7, design.cost
    ok(f"POST /v1/codesign: {design.status.value}, cost {design.cost:.7f}")

    sweep = sweep_handler.sync(client=client, body=models.SweepRequest.from_dict(load("examples/requests/sweep-fading.json")))
    assert isinstance(sweep, models.SweepResponse), type(sweep)
    assert all(point.results for point in sweep.points)
    ok(f"POST /v1/sweep: {len(sweep.points)} points, first {sweep.points[0].results[0].status.value}")

    submitted = submit_job.sync(client=client, body=models.SubmitCodesignJob(kind=models.SubmitCodesignJobKind.CODESIGN, request=worked))
    assert isinstance(submitted, models.CodesignJob), type(submitted)
    job = follow(client, submitted)
    assert isinstance(job, models.CodesignJob) and job.state == models.JobStateDto.SUCCEEDED, job
    assert isinstance(job.result, models.CodesignResponse), type(job.result)
    assert isinstance(job.result.cost, float) and abs(job.result.cost - WORKED_COST) < 5e-7
    ok(f"POST /v1/jobs (codesign): {job.state.value}, result.cost {job.result.cost:.7f}")

    deferred = codesign_handler.sync_detailed(client=client, body=worked, prefer="respond-async")
    assert deferred.status_code == 202 and isinstance(deferred.parsed, models.CodesignJob), deferred
    assert deferred.headers["location"] == f"/v1/jobs/{deferred.parsed.id}"
    ended = follow(client, deferred.parsed)
    assert isinstance(ended.result, models.CodesignResponse) and ended.result.cost is not None
    ok(f"POST /v1/codesign (Prefer: respond-async): 202, job {ended.state.value}")

    refused = mati.sync_detailed(client=client, body=models.MatiRequest(l=17.887, zeta=26.5415, lambda_bar=1.2))
    assert refused.status_code == 422 and isinstance(refused.parsed, models.Problem), refused
    assert refused.parsed.type_ == models.ProblemType.URNSDMC_CODESIGNPROBLEMINVALID_FIELD
    assert refused.parsed.field == "lambda_bar", refused.parsed.field
    ok(f"POST /v1/mati 422 at {refused.parsed.field}: {refused.parsed.detail}")

print(f"client: every operation ran; {contract.checked} JSON answers matched their schemas")
