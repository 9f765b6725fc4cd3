"""SCIP on the floor program of mathematics section 13, for the instances `scripts/floor-vs-scip`
writes: the bilinear program in Y(s, a) and Z_i(r, s, a, p) exactly as SPEC section 10 states it
(decentralisation rows as quadratic equalities), solved to a relative gap of 1e-6.

    floor_side_by_side.py TIME_LIMIT_S FLOOR.json ...

Prints one line per floor: its file, SCIP's status, objective, dual bound and seconds.
"""

import json
import sys
import time

from pyscipopt import Model, quicksum


def growth_rate(plant, growth):
    a = plant["A"]
    if growth == "log_norm":
        return max(a[i][i] + sum(abs(v) for j, v in enumerate(row) if j != i) for i, row in enumerate(a))
    return max(sum(abs(v) for v in row) for row in a)


def solve(floor, time_limit):
    env = floor["environment"]
    states, actions = env["states"], env["actions"]
    q = env["transitions"]
    cm = env.get("cost", {})
    m = Model()
    m.hideOutput()
    m.setParam("limits/time", time_limit)
    m.setParam("limits/gap", 1e-6)
    y = {(s, a): m.addVar(lb=0, ub=1) for s in states for a in actions}
    nu = {s: quicksum(y[s, a] for a in actions) for s in states}
    m.addCons(quicksum(y.values()) == 1)
    objective = quicksum(cm.get(s, {}).get(a, 0.0) * y[s, a] for s in states for a in actions)
    for lp in floor["loops"]:
        rates = [r["name"] for r in lp["rates"]]
        powers = [p["name"] for p in lp["powers"]]
        lam = {r["name"]: r["lambda"] for r in lp["rates"]}
        rate_cost = {r["name"]: r.get("cost", 0.0) for r in lp["rates"]}
        power_cost = {p["name"]: p.get("cost", 0.0) for p in lp["powers"]}
        extra = lp.get("comm_cost", {})
        ch = lp["channel"]
        weight = lp.get("weight", 1.0)
        stability = lp.get("stability", {})
        lb = growth_rate(lp["plant"], stability.get("growth", "norm"))
        t = stability.get("interval_s", 0.0)
        z = {(r, s, a, p): m.addVar(lb=0, ub=1) for r in rates for s in states for a in actions for p in powers}
        w = {(r, s, p): quicksum(z[r, s, a, p] for a in actions) for r in rates for s in states for p in powers}
        for s in states:
            for a in actions:
                m.addCons(quicksum(z[r, s, a, p] for r in rates for p in powers) == y[s, a])
        for r2 in rates:
            for s2 in states:
                inflow = quicksum(
                    ch.get(r, {}).get(s, {}).get(p, {}).get(r2, 0.0) * q[s][a].get(s2, 0.0) * z[r, s, a, p]
                    for r in rates for s in states for a in actions for p in powers
                )
                m.addCons(quicksum(z[r2, s2, a, p] for a in actions for p in powers) == inflow)
        m.addCons(quicksum(-__import__("math").log(lam[r]) * z[r, s, a, p] for (r, s, a, p) in z) >= lb * t)
        for (r, s, a, p), v in z.items():
            m.addCons(v * nu[s] == y[s, a] * w[r, s, p])
        objective += weight * quicksum(
            (rate_cost[r] + power_cost[p] + extra.get(r, {}).get(s, {}).get(p, 0.0)) * z[r, s, a, p]
            for (r, s, a, p) in z
        )
    m.setObjective(objective, "minimize")
    started = time.perf_counter()
    m.optimize()
    seconds = time.perf_counter() - started
    value = m.getObjVal() if m.getNSols() > 0 else float("nan")
    return m.getStatus(), value, m.getDualbound(), seconds


def main():
    time_limit = float(sys.argv[1])
    for path in sys.argv[2:]:
        with open(path) as f:
            floor = json.load(f)
        status, value, bound, seconds = solve(floor, time_limit)
        print(f"{path} {status} {value:.9f} {bound:.9f} {seconds:.2f}", flush=True)


if __name__ == "__main__":
    main()
