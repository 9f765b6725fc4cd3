"""The service's almost-sure co-design of plant floors against HiGHS on the same LP, in one run.

    side_by_side.py BASE_URL REPEATS W [W ...]

For each floor (scripts/floor W) it times POST /v1/codesign end to end (JSON written, sent,
answered and parsed) and HiGHS's solve of the joint occupation LP of mathematics sections 4
and 9, built here from the same JSON: variables z(r, s, a, p) >= 0, the balance of every
(rate, state), sum z = 1, and sum_r m_r ln(1/lambda_r) >= L_b T with L_b the plant's growth rate
as the service reports it. It prints both medians, their ratio and both costs.
"""

import json
import math
import statistics
import subprocess
import sys
import time
import urllib.request

import highspy
import numpy as np
import scipy.sparse as sp


def floor(w):
    out = subprocess.run([sys.executable, "scripts/floor", str(w)], check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout)


def post(base, body):
    data = json.dumps(body).encode()
    request = urllib.request.Request(base + "/v1/codesign", data=data,
                                     headers={"content-type": "application/json"})
    with urllib.request.urlopen(request, timeout=600) as reply:
        return json.loads(reply.read())


def occupation_lp(spec, growth_rate):
    """The joint almost-sure LP of `spec`: (cost, A_eq, b_eq, g, b) over z(r, s, a, p)."""
    rates = [r["name"] for r in spec["rates"]]
    powers = [p["name"] for p in spec["powers"]]
    env = spec["environment"]
    states, actions = env["states"], env["actions"]
    m, ns, na, npw = len(rates), len(states), len(actions), len(powers)
    rate_of = {r: i for i, r in enumerate(rates)}
    state_of = {s: i for i, s in enumerate(states)}
    extra = spec.get("comm_cost") or {}
    n = m * ns * na * npw
    cost = np.zeros(n)
    rows, cols, vals = [], [], []
    for r, rn in enumerate(rates):
        for s, sn in enumerate(states):
            for a, an in enumerate(actions):
                q = env["transitions"][sn][an]
                control = (env.get("cost") or {}).get(sn, {}).get(an, 0.0)
                for p, pn in enumerate(powers):
                    j = ((r * ns + s) * na + a) * npw + p
                    comm = spec["rates"][r]["cost"] + spec["powers"][p]["cost"]
                    comm += extra.get(rn, {}).get(sn, {}).get(pn, 0.0)
                    cost[j] = comm + control
                    rows.append(r * ns + s)
                    cols.append(j)
                    vals.append(1.0)
                    for r2n, pr in spec["channel"][rn][sn][pn].items():
                        for s2n, ps in q.items():
                            if pr * ps != 0.0:
                                rows.append(rate_of[r2n] * ns + state_of[s2n])
                                cols.append(j)
                                vals.append(-pr * ps)
    balance = sp.csr_matrix((vals, (rows, cols)), shape=(m * ns, n))[: m * ns - 1]
    a_eq = sp.vstack([balance, sp.csr_matrix(np.ones((1, n)))]).tocsc()
    b_eq = np.zeros(m * ns)
    b_eq[-1] = 1.0
    weight = [math.log(1.0 / r["lambda"]) for r in spec["rates"]]
    g = np.repeat(np.array(weight), ns * na * npw)
    b = growth_rate * spec["stability"]["interval_s"]
    return cost, a_eq, b_eq, g, b


def highs(cost, a_eq, b_eq, g, b):
    n = len(cost)
    a = sp.vstack([a_eq, sp.csr_matrix(g.reshape(1, -1))]).tocsc()
    lower = np.concatenate([b_eq, [b]])
    upper = np.concatenate([b_eq, [highspy.kHighsInf]])
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = n, a.shape[0]
    lp.col_cost_ = cost
    lp.col_lower_, lp.col_upper_ = np.zeros(n), np.ones(n)
    lp.row_lower_, lp.row_upper_ = lower, upper
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_, lp.a_matrix_.index_ = a.indptr, a.indices
    lp.a_matrix_.value_ = a.data
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.passModel(lp)
    started = time.perf_counter()
    h.run()
    elapsed = time.perf_counter() - started
    status = h.modelStatusToString(h.getModelStatus())
    return elapsed, h.getInfo().objective_function_value, status


def main():
    base, repeats = sys.argv[1], int(sys.argv[2])
    print("floor  variables  service (HTTP)  HiGHS     HiGHS/service  service cost        HiGHS cost          relative difference")
    for w in map(int, sys.argv[3:]):
        spec = floor(w)
        first = post(base, spec)
        lp = occupation_lp(spec, first["plant"]["growth_rate"])
        service, solver = [], []
        for _ in range(repeats):
            started = time.perf_counter()
            answer = post(base, spec)
            service.append(time.perf_counter() - started)
            elapsed, objective, status = highs(*lp)
            solver.append(elapsed)
        if status != "Optimal" or answer["status"] != "optimal":
            sys.exit(f"{w} x {w}: service {answer['status']}, HiGHS {status}")
        t_service, t_highs = statistics.median(service), statistics.median(solver)
        cost = answer["cost"]
        print(f"{w:>2} x {w:<2} {len(lp[0]):>9,}  {t_service * 1e3:>11.0f} ms  {t_highs * 1e3:>6.0f} ms"
              f"  {t_highs / t_service:>12.1f}x  {cost:.15f}  {objective:.15f}"
              f"  {abs(cost - objective) / max(1.0, abs(objective)):.1e}")


if __name__ == "__main__":
    main()
