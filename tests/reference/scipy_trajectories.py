"""Reference trajectories for sinew, integrated independently with SciPy.

Produces two JSON files next to this script:

    sphere_muscle_trajectory.json    particle on a sphere, wrapping muscle
    double_pendulum_trajectory.json  two rigid links, gravity, spring muscle,
                                     muscle damper and joint damper

The symbolic models are the builders of sympy_reference.py (same
definitions, default parameters): sympy LagrangesMethod mass_matrix M and
forcing f (convention M*qdd = f), derived without simplify().  M, f, T and V
are lambdified with numpy (cse=True) and the first-order system

    xdot = [qd; solve(M, f)],   x = [q..., qd...]

is integrated with scipy.integrate.solve_ivp(method="DOP853", rtol=1e-12,
atol=1e-12, t_eval=np.linspace(0, 10, 101)).

Each file: {"model", "generator", "params", "x0", "t", "x" (one [q..., qd...]
per t), "energy" (T + V per t), "coordinates", "solver_stats"}.  Floats are written with repr (full precision).  For the
double pendulum T + V is not conserved (dampers); it is recorded anyway.

Rerun (from the repository root):

    python3 tests/reference/scipy_trajectories.py

Requires sympy==1.14.0, numpy, scipy.
"""

import json
import os
import sys
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402
import scipy  # noqa: E402
import sympy as sp  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

import sympy_reference as ref  # noqa: E402

RTOL = 1e-12
ATOL = 1e-12
T_EVAL = np.linspace(0.0, 10.0, 101)
GENERATOR = f"scipy {scipy.__version__} solve_ivp DOP853 rtol=atol=1e-12"
OUT_DIR = os.path.dirname(os.path.abspath(__file__))

INITIAL_STATES = {
    # [q..., qd...]
    "sphere_muscle": [1.2, 0.4, 0.5, -0.8],
    "double_pendulum": [0.5, 0.3, 0.0, 0.1],
}


def make_numeric(model):
    """Lambdify M, f, T, V (numpy) with plain symbols for q and qd."""
    coords = model["coords"]
    n = len(coords)
    q_syms = sp.symbols(f"q_0:{n}")
    qd_syms = sp.symbols(f"qd_0:{n}")
    rep_d = {qi.diff(ref.t): s for qi, s in zip(coords, qd_syms)}
    rep_q = {qi: s for qi, s in zip(coords, q_syms)}

    def plain(expr):
        expr = sp.sympify(expr).xreplace(rep_d).xreplace(rep_q)
        leftover = (expr.atoms(sp.Function) & set(coords)) | expr.atoms(sp.Derivative)
        assert not leftover, leftover
        return expr

    args = list(q_syms) + list(qd_syms) + list(model["params"])
    Mf_exprs = [plain(e) for e in model["M"]] + [plain(e) for e in model["f"]]
    E_exprs = [plain(model["T"]), plain(model["V"])]
    Mf_fn = sp.lambdify(args, Mf_exprs, modules="numpy", cse=True)
    E_fn = sp.lambdify(args, E_exprs, modules="numpy", cse=True)

    def rhs(_t, x, params):
        vals = Mf_fn(*x, *params)
        M = np.array(vals[: n * n], dtype=float).reshape(n, n)
        f = np.array(vals[n * n:], dtype=float)
        qdd = np.linalg.solve(M, f)
        return np.concatenate([x[n:], qdd])

    def energy(x, params):
        T, V = E_fn(*x, *params)
        return float(T) + float(V)

    return rhs, energy


def run(builder):
    wall0 = time.perf_counter()
    model = builder()
    name = model["model"]
    params = [float(v) for v in model["defaults"]]
    x0 = [float(v) for v in INITIAL_STATES[name]]
    rhs, energy = make_numeric(model)

    t0 = time.perf_counter()
    sol = solve_ivp(
        rhs, (0.0, 10.0), np.array(x0), method="DOP853",
        rtol=RTOL, atol=ATOL, t_eval=T_EVAL, args=(params,),
    )
    integ_secs = time.perf_counter() - t0
    assert sol.success, sol.message

    xs = [[float(v) for v in sol.y[:, i]] for i in range(sol.y.shape[1])]
    energies = [energy(x, params) for x in xs]
    wall = time.perf_counter() - wall0
    data = {
        "model": name,
        "generator": GENERATOR,
        "coordinates": model["coord_names"],
        "params": dict(zip(model["param_names"], params)),
        "x0": x0,
        "t": [float(v) for v in sol.t],
        "x": xs,
        "energy": energies,
        "solver_stats": {"nfev": int(sol.nfev), "status": int(sol.status)},
    }
    path = os.path.join(OUT_DIR, name + "_trajectory.json")
    with open(path, "w") as fh:
        json.dump(data, fh, indent=1)
        fh.write("\n")
    drift = max(abs(e - energies[0]) for e in energies) / abs(energies[0])
    print(f"{name}: derive {model['seconds']:.2f} s, integrate {integ_secs:.2f} s "
          f"(nfev={sol.nfev}), total {wall:.2f} s")
    print(f"  x(10) = {xs[-1]!r}")
    print(f"  E(0) = {energies[0]!r}, E(10) = {energies[-1]!r}, "
          f"max rel |E-E0| = {drift:.3e}")
    print(f"  wrote {path}")
    return name, drift


def main():
    print(GENERATOR)
    results = dict(run(b) for b in (ref.sphere_muscle, ref.double_pendulum))
    assert results["sphere_muscle"] < 1e-9, results["sphere_muscle"]


if __name__ == "__main__":
    main()
