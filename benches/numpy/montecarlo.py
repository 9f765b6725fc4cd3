"""The Monte Carlo of mathematics section 7 in numpy, vectorised over runs: the reference the
service's simulation is timed against (scripts/mc-vs-numpy).

Every run advances at once, one transmission per step, in arrays of shape (runs, ...): the box
quantizer's update, the i.i.d. rate draw, the exact interval map `expm([[A, BK], [0, A+BK]] T)`
as one matrix product, the box's growth and the divergence test. It computes what the service
answers for an i.i.d. rate law: the envelope of `||x||_inf` and of each component at the
samples, the diverged runs, the final norms, the rate frequencies and the box's exponent.
Random numbers come from numpy's own generator, so the answers agree with the service's in
distribution, not bit for bit.
"""

import numpy as np

EPS = np.finfo(float).eps
TINY = np.finfo(float).tiny


def expm(m):
    """exp(m) by scaling and squaring with an 18-term Taylor series (m is small and dense)."""
    norm = np.abs(m).sum(axis=1).max()
    squarings = max(0, int(np.ceil(np.log2(norm / 0.25)))) if norm > 0.25 else 0
    a = m / 2.0**squarings
    term = np.eye(len(m))
    total = term.copy()
    for k in range(1, 19):
        term = term @ a / k
        total = total + term
    for _ in range(squarings):
        total = total @ total
    return total


def simulate(body, runs, interval_s, seed):
    """Runs the simulation `body` (a /v1/simulate request with an i.i.d. rate law)."""
    plant = body["plant"]
    a = np.array(plant["A"], dtype=float)
    b = np.array(plant["B"], dtype=float)
    k = np.array(plant["K"], dtype=float)
    n = len(a)
    bk = b @ k
    closed = np.block([[a, bk], [np.zeros((n, n)), a + bk]])
    phi_t = expm(closed * interval_s).T
    growth = np.exp(np.abs(a).sum(axis=1).max() * interval_s)
    names = [r["name"] for r in body["rates"]]
    bits = np.array([r["bits"] for r in body["rates"]])
    cells_of = 2.0 ** bits
    probs = np.array([body["rate_law"]["iid"][name] for name in names])
    cumulative = np.cumsum(probs)
    steps = max(1, int(round(body["horizon_s"] / interval_s)))
    samples = body.get("samples", 101)
    sample_steps = {int(round(i * steps / (samples - 1))) for i in range(samples)}
    x0 = np.array(body.get("x0", [1.0] * n), dtype=float)
    xhat0 = np.array(body.get("xhat0", [0.0] * n), dtype=float)
    threshold = body.get("divergence_factor", 1e6) * max(np.abs(x0).max(), TINY)

    rng = np.random.default_rng(seed)
    z = np.tile(np.concatenate([x0, xhat0]), (runs, 1))
    xi = np.full(runs, max(np.abs(x0 - xhat0).max(), TINY))
    r = np.zeros(runs, dtype=np.int64)
    diverged = np.zeros(runs, dtype=bool)
    contained = np.ones(runs, dtype=bool)
    rate_counts = np.zeros((runs, len(bits)))
    env_norm = []
    env_components = []
    rate_index = np.arange(len(bits))
    with np.errstate(all="ignore"):
        for step in range(steps + 1):
            x, xhat = z[:, :n], z[:, n:]  # views: the updates below write into z
            if step in sample_steps:
                live = ~diverged
                env_norm.append(np.abs(x[live]).max(axis=1))
                env_components.append(x[live])
            if step == steps:
                break
            # Transmission: the packet's bits refine the box around x.
            cells = cells_of[r]
            refine = cells > 1.0
            width = 2.0 * xi / cells
            low = xhat - xi[:, None]
            cell = np.clip(np.floor((x - low) / width[:, None]), 0.0, cells[:, None] - 1.0)
            np.copyto(xhat, low + (cell + 0.5) * width[:, None], where=refine[:, None])
            floor = 16.0 * EPS * np.abs(xhat).max(axis=1)
            xi = np.where(refine, np.maximum(np.maximum(xi / cells, floor), TINY), xi)
            error = np.abs(x - xhat).max(axis=1)
            scale = np.abs(x).max(axis=1)
            contained &= diverged | (error <= xi * (1.0 + 1e-9) + 4.0 * EPS * scale)
            rate_counts += r[:, None] == rate_index
            # The next rate, then the interval: (x, xhat) advance exactly, the box grows.
            r = np.searchsorted(cumulative, rng.random(runs), side="right").clip(0, len(bits) - 1)
            z = z @ phi_t
            xi = np.maximum(xi * growth, TINY)
            norm = np.abs(z[:, :n]).max(axis=1)
            diverged |= ~(norm <= threshold)
    frequency = rate_counts / steps
    mean_bits = frequency @ bits
    box_exponent = np.log(growth) - np.log(2.0) * mean_bits
    finals = np.sort(np.abs(z[~diverged, :n]).max(axis=1))
    return {
        "diverged_runs": int(diverged.sum()),
        "final_norm_median": float(finals[len(finals) // 2]) if len(finals) else None,
        "rate_frequency": {name: float(f) for name, f in zip(names, frequency.mean(axis=0))},
        "box_exponent": float(box_exponent.mean()),
        "envelope_max": [float(v.max()) if len(v) else None for v in env_norm],
        "contained": bool(contained.all()),
    }
