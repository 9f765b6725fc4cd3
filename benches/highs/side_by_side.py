"""The service's co-design of plant floors against HiGHS on the same LP, in one run.

    side_by_side.py BASE_URL REPEATS W [W ...]

For each floor (scripts/floor W) and each of two certificates it times POST /v1/codesign end to
end (JSON written, sent, answered and parsed) and HiGHS's solve of the same joint occupation LP
(mathematics section 4), built here from the same JSON: variables z(r, s, a, p) in [0, 1], the
balance of every (rate, state), sum z = 1, and
- almost_sure at 0.035 s (section 9): sum_r m_r ln(1/lambda_r) >= L_b T, with L_b the plant's
  growth rate as the service reports it;
- theorem1_linear at 0.005 s, method lp (the one-norm program of section 5): for every rate j,
  sum_i lambda_i^2 w_ij <= (lambda_bar^2 / M) m_j, with the level lambda_bar the service reports.
It prints both medians, their ratio and both costs.
"""

import json
import statistics
import subprocess
import sys
import time
import urllib.request

import highspy
import numpy as np
import scipy.sparse as sp


CERTIFICATES = [("almost_sure", "0.035"), ("theorem1_linear", "0.005")]


def floor(w, certificate, interval_s):
    out = subprocess.run([sys.executable, "scripts/floor", str(w), "--certificate", certificate,
                          "--interval-s", interval_s], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def post(base, body):
    data = json.dumps(body).encode()
    request = urllib.request.Request(base + "/v1/codesign", data=data,
                                     headers={"content-type": "application/json"})
    with urllib.request.urlopen(request, timeout=600) as reply:
        return json.loads(reply.read())


def occupation_lp(spec, answer):
    """The joint LP of `spec` under its certificate: (cost, A_eq, b_eq, G, lower) over
    z(r, s, a, p), the side rows G z >= lower."""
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
    rate_of_var = np.repeat(np.arange(m), ns * na * npw)
    lambdas = np.array([r["lambda"] for r in spec["rates"]])
    if spec["stability"]["certificate"] == "almost_sure":
        g = np.log(1.0 / lambdas)[rate_of_var].reshape(1, -1)
        lower = np.array([answer["plant"]["growth_rate"] * spec["stability"]["interval_s"]])
        return cost, a_eq, b_eq, sp.csr_matrix(g), lower
    # The one-norm rows, as (lambda_bar^2 / M) m_j - sum_i lambda_i^2 w_ij >= 0.
    level = answer["lambda_bar"] ** 2 / m
    rows, cols, vals = [], [], []
    for r, rn in enumerate(rates):
        for s, sn in enumerate(states):
            for p, pn in enumerate(powers):
                flow = sum(lambdas[rate_of[r2n]] ** 2 * pr
                           for r2n, pr in spec["channel"][rn][sn][pn].items())
                for a in range(na):
                    rows.append(r)
                    cols.append(((r * ns + s) * na + a) * npw + p)
                    vals.append(level - flow)
    g = sp.csr_matrix((vals, (rows, cols)), shape=(m, n))
    return cost, a_eq, b_eq, g, np.zeros(m)


def highs(cost, a_eq, b_eq, g, side_lower):
    n = len(cost)
    a = sp.vstack([a_eq, g]).tocsc()
    lower = np.concatenate([b_eq, side_lower])
    upper = np.concatenate([b_eq, np.full(len(side_lower), highspy.kHighsInf)])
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
    print("floor  certificate      variables  service (HTTP)  HiGHS     HiGHS/service  "
          "service cost        HiGHS cost          relative difference")
    for w, (certificate, interval_s) in ((w, c) for w in map(int, sys.argv[3:]) for c in CERTIFICATES):
        spec = floor(w, certificate, interval_s)
        first = post(base, spec)
        lp = occupation_lp(spec, first)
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
        print(f"{w:>2} x {w:<2} {certificate:<16} {len(lp[0]):>9,}  {t_service * 1e3:>11.0f} ms  {t_highs * 1e3:>6.0f} ms"
              f"  {t_highs / t_service:>12.1f}x  {cost:.15f}  {objective:.15f}"
              f"  {abs(cost - objective) / max(1.0, abs(objective)):.1e}")


if __name__ == "__main__":
    main()
