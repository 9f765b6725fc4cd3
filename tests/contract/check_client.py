"""Calls every endpoint of a running service through a Python client generated from its OpenAPI
document, with the README's examples, and checks that each answer parses into the generated model
and converts back to exactly the JSON the service sent (nothing dropped, every enum value known);
then submits a job through its kind's typed body and follows it to its end the same way.

Every answer is also checked against the schema its route documents (clients/python/contract.py).

Usage: python check_client.py BASE_URL CLIENT_PARENT_DIR REPO_ROOT
"""

import json
import sys
import time
from pathlib import Path

base, client_parent, root = sys.argv[1], sys.argv[2], Path(sys.argv[3])
sys.path.insert(0, client_parent)
sys.path.insert(0, str(root / "clients/python"))

from client import Client  # noqa: E402
from client.api.analysis import floor_stability, mati, stability  # noqa: E402
from client.api.channels import estimate, rayleigh  # noqa: E402
from client.api.codesign import codesign_handler, floor_codesign  # noqa: E402
from client.api.service import healthz, readyz  # noqa: E402
from client.api.simulation import (  # noqa: E402
    simulate_handler,
    simulate_mati_handler,
    simulate_mati_sweep_handler,
)
from client.api.studies import floor_sweep, sweep_handler, tradeoff_handler  # noqa: E402
from client.api.jobs import get_job, submit_job  # noqa: E402
from client import models  # noqa: E402
from contract import Contract  # noqa: E402


def load(path):
    return json.loads((root / path).read_text())


MATI = {"L": 17.887, "zeta": 26.5415}
CASES = [
    ("healthz", healthz, None, None, 200, models.Health),
    ("readyz", readyz, None, None, 200, models.Health),
    ("mati lambda_bar", mati, models.MatiRequest, {**MATI, "lambda_bar": 0.64}, 200, models.MatiResponse),
    ("mati interval", mati, models.MatiRequest, {**MATI, "interval_s": 0.01}, 200, models.MatiResponse),
    (
        "mati pbar",
        mati,
        models.MatiRequest,
        {
            **MATI,
            "rates": [{"name": "r1", "lambda": 1.0}, {"name": "r2", "lambda": 0.5}],
            "pbar": {"r1": {"r1": 0.2, "r2": 0.8}, "r2": {"r1": 0.2, "r2": 0.8}},
        },
        200,
        models.MatiResponse,
    ),
    ("mati 422", mati, models.MatiRequest, {**MATI, "lambda_bar": 1.2}, 422, models.Problem),
    (
        "stability",
        stability,
        models.StabilityRequest,
        load("examples/requests/stability-worked.json"),
        200,
        models.StabilityResponse,
    ),
    ("rayleigh", rayleigh, models.RayleighRequest, load("examples/requests/rayleigh.json"), 200, models.RayleighResponse),
    (
        "estimate",
        estimate,
        models.EstimateRequest,
        load("examples/requests/estimate.json"),
        200,
        models.EstimateResponse,
    ),
    (
        "codesign joint exact",
        codesign_handler,
        models.CodesignRequest,
        load("tests/fixtures/worked-instance.json"),
        200,
        models.CodesignResponse,
    ),
    (
        "codesign paper sdp",
        codesign_handler,
        models.CodesignRequest,
        {**load("tests/fixtures/worked-instance.json"), "model": "paper", "method": "sdp"},
        200,
        models.CodesignResponse,
    ),
    (
        "codesign sdp on three rates 422",
        codesign_handler,
        models.CodesignRequest,
        load("tests/golden/codesign-error-sdp-three-rates.json")["request"]["body"],
        422,
        models.Problem,
    ),
    (
        "codesign require unmet 422",
        codesign_handler,
        models.CodesignRequest,
        load("examples/requests/codesign-gate-unmet.json"),
        422,
        models.Problem,
    ),
    (
        "mati certificates",
        mati,
        models.MatiRequest,
        load("examples/requests/mati-certificates-iid.json"),
        200,
        models.MatiResponse,
    ),
    (
        "mati over a logged chain",
        mati,
        models.MatiRequest,
        load("examples/requests/mati-posterior.json"),
        200,
        models.MatiResponse,
    ),
    (
        "stability certificates",
        stability,
        models.StabilityRequest,
        load("examples/requests/stability-certificates.json"),
        200,
        models.StabilityResponse,
    ),
    (
        "codesign almost sure",
        codesign_handler,
        models.CodesignRequest,
        load("examples/requests/codesign-almost-sure.json"),
        200,
        models.CodesignResponse,
    ),
    (
        "simulate mati almost sure",
        simulate_mati_handler,
        models.SimulateMatiRequest,
        load("examples/requests/simulate-mati-almost-sure.json"),
        200,
        models.SimulateMatiResponse,
    ),
    (
        "simulate",
        simulate_handler,
        models.SimulateRequest,
        load("examples/requests/simulate-batch-reactor.json"),
        200,
        models.SimulateResponse,
    ),
    (
        "simulate mati",
        simulate_mati_handler,
        models.SimulateMatiRequest,
        load("examples/requests/simulate-mati-batch-reactor.json"),
        200,
        models.SimulateMatiResponse,
    ),
    (
        "sweep",
        sweep_handler,
        models.SweepRequest,
        load("examples/requests/sweep-fading.json"),
        200,
        models.SweepResponse,
    ),
    (
        "sweep 422",
        sweep_handler,
        models.SweepRequest,
        load("tests/golden/sweep-breaks-row.json")["request"]["body"],
        422,
        models.Problem,
    ),
    (
        "tradeoff",
        tradeoff_handler,
        models.TradeoffRequest,
        load("examples/requests/tradeoff-interval.json"),
        200,
        models.TradeoffResponse,
    ),
    (
        "simulate mati sweep",
        simulate_mati_sweep_handler,
        models.SimulateMatiSweepRequest,
        load("examples/requests/simulate-mati-sweep-fig4.json"),
        200,
        models.MatiSweepResponse,
    ),
    (
        "floor codesign",
        floor_codesign,
        models.FloorCodesignRequest,
        load("examples/requests/floor-three-loops.json"),
        200,
        models.FloorCodesignResponse,
    ),
    (
        "floor codesign maximize interval",
        floor_codesign,
        models.FloorCodesignRequest,
        load("examples/requests/floor-maximize-interval.json"),
        200,
        models.FloorCodesignResponse,
    ),
    (
        "floor codesign 422",
        floor_codesign,
        models.FloorCodesignRequest,
        load("tests/golden/floor-error-duplicate-name.json")["request"]["body"],
        422,
        models.Problem,
    ),
    (
        "floor stability",
        floor_stability,
        models.FloorStabilityRequest,
        load("examples/requests/floor-stability.json"),
        200,
        models.FloorStabilityResponse,
    ),
    (
        "floor sweep",
        floor_sweep,
        models.FloorSweepRequest,
        load("examples/requests/floor-sweep.json"),
        200,
        models.FloorSweepResponse,
    ),
]

failed = 0
contract = Contract(root / "openapi/openapi.json")
hooks = {"event_hooks": {"response": [contract.check]}}
with Client(base_url=base, timeout=120.0, httpx_args=hooks) as client:
    for name, op, request_model, body, status, response_model in CASES:
        kwargs = {} if request_model is None else {"body": request_model.from_dict(body)}
        if request_model is not None and kwargs["body"].to_dict() != body:
            print(f"FAIL {name}: the request model does not round-trip the example")
            failed += 1
            continue
        try:
            reply = op.sync_detailed(client=client, **kwargs)
        except AssertionError as broken:
            print(f"FAIL {name}: {broken}")
            failed += 1
            continue
        problems = []
        if reply.status_code != status:
            problems.append(f"status {reply.status_code}, expected {status}")
        if not isinstance(reply.parsed, response_model):
            problems.append(f"parsed as {type(reply.parsed).__name__}, expected {response_model.__name__}")
        elif reply.parsed.to_dict() != json.loads(reply.content):
            problems.append("the generated model does not round-trip the answer")
        if problems:
            failed += 1
            print(f"FAIL {name}: {'; '.join(problems)}")
        else:
            print(f"ok   {name}")

    # A job submitted through its kind's typed body, followed to its end through `get_job`: the
    # answers parse into that kind's job model (`FloorSweepJob`: its progress, and its result a
    # `FloorSweepResponse`) and convert back exactly.
    job_body = load("examples/requests/job-floor-sweep.json")
    submitted = submit_job.sync_detailed(
        client=client, body=models.SubmitFloorSweepJob.from_dict(job_body)
    )
    problems = []
    if submitted.status_code != 202 or not isinstance(submitted.parsed, models.FloorSweepJob):
        problems.append(f"submit: status {submitted.status_code}, {type(submitted.parsed).__name__}")
    else:
        job_id, seen = submitted.parsed.id, 0
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            reply = get_job.sync_detailed(job_id, client=client)
            seen += 1
            if not isinstance(reply.parsed, models.FloorSweepJob):
                problems.append(f"get: parsed as {type(reply.parsed).__name__}")
                break
            if reply.parsed.to_dict() != json.loads(reply.content):
                problems.append(f"get: the job model does not round-trip {reply.content[:200]!r}")
                break
            if reply.parsed.state.value in ("succeeded", "failed", "cancelled"):
                if reply.parsed.state.value != "succeeded":
                    problems.append(f"the job ended {reply.parsed.state.value}")
                elif not isinstance(reply.parsed.result, models.FloorSweepResponse):
                    problems.append(f"the result parsed as {type(reply.parsed.result).__name__}")
                elif reply.parsed.result.points[0].results[0].status.value != "optimal":
                    problems.append("the job's first point is not optimal")
                break
            time.sleep(0.05)
        else:
            problems.append("the job did not end within 60 s")
    if problems:
        failed += 1
        print(f"FAIL floor sweep job: {'; '.join(problems)}")
    else:
        print(f"ok   floor sweep job ({seen} polls)")

print(f"client: {len(CASES) + 1 - failed} passed, {failed} failed; {contract.checked} answers matched their schemas")
sys.exit(1 if failed else 0)
