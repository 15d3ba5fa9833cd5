"""Kalman and particle filters: imunoise against the peers, same data, one run.

The study's model (Hu 2019): AR(1) x_k = 0.174 x_{k-1} + w_k, z_k = x_k + v_k,
with Q = R = 1. Printed for each tool: the best wall time of several runs,
the throughput, the ratio to imunoise, and how far its estimates are from
the exact Kalman filter (every filter here estimates the same posterior
mean, so this shows they did the same work). Not a test: no timing is
asserted anywhere.

* Particle filter, 1000 particles, 1e5 steps, resampling every step
  (systematic): imunoise ``ParticleFilter(..., ess_threshold=1.0)``; a
  numpy-vectorised bootstrap filter (systematic resampling by
  ``np.searchsorted``); the ``particles`` library's ``SMC`` with its
  ``Bootstrap`` model. ``particles`` 0.4 pins numpy < 2, so it lives in its
  own environment: the script runs it there in a subprocess, looking for
  that environment's python in ``$PARTICLES_PYTHON``, then
  ``/work/venvs/particles/bin/python``, then the current one, and says so
  when none has it (``python -m venv ENV && ENV/bin/pip install particles``
  makes one).
* Kalman filter, 1e6 steps: imunoise ``KalmanFilter.filter`` against
  statsmodels ``SARIMAX(z, order=(1, 0, 0), measurement_error=True).filter``
  with the same parameters (their log-likelihoods agree to rounding).

    python benchmarks/filters.py                       # the figures of the README
    python benchmarks/filters.py --pf-steps 20000 --kf-steps 200000 --runs 2

BLAS is held to one thread (its idle threads otherwise spin on a core the
filters need); imunoise runs one channel, so one core.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

PHI, Q, R = 0.174, 1.0, 1.0

PARTICLES_CHILD = r"""
import json, sys, time
import numpy as np
import particles
from particles import distributions as dists
from particles import state_space_models as ssm
from particles.collectors import Moments

z = np.load(sys.argv[1])
n_particles, runs, out = int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
phi, q, r = float(sys.argv[5]), float(sys.argv[6]), float(sys.argv[7])

class AR1(ssm.StateSpaceModel):
    default_params = {"phi": phi, "sq": q ** 0.5, "sr": r ** 0.5}
    def PX0(self):
        return dists.Normal(scale=self.sq / np.sqrt(1.0 - self.phi ** 2))
    def PX(self, t, xp):
        return dists.Normal(loc=self.phi * xp, scale=self.sq)
    def PY(self, t, xp, x):
        return dists.Normal(loc=x, scale=self.sr)

best = float("inf")
for k in range(runs):
    np.random.seed(k)
    fk = ssm.Bootstrap(ssm=AR1(), data=z)
    alg = particles.SMC(fk=fk, N=n_particles, resampling="systematic", ESSrmin=1.0,
                        collect=[Moments()], store_history=False, verbose=False)
    t0 = time.perf_counter()
    alg.run()
    best = min(best, time.perf_counter() - t0)
np.save(out, np.array([m["mean"] for m in alg.summaries.moments]))
print(json.dumps({"time": best, "version": getattr(particles, "__version__", "?")}))
"""


def best_time(fn, runs: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def simulate(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    w = rng.standard_normal(n) * np.sqrt(Q)
    x = np.empty(n)
    prev = rng.standard_normal() * np.sqrt(Q / (1 - PHI**2))
    for t in range(n):  # a plain loop: the data are made once
        prev = PHI * prev + w[t]
        x[t] = prev
    return x + rng.standard_normal(n) * np.sqrt(R)


def numpy_pf(z: np.ndarray, n_particles: int, seed: int) -> np.ndarray:
    """Bootstrap filter, numpy-vectorised over particles; systematic resampling by searchsorted."""
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(n_particles) * np.sqrt(Q / (1 - PHI**2))
    sq, c = np.sqrt(Q), -0.5 / R
    grid = np.arange(n_particles) / n_particles
    est = np.empty(z.size)
    for t, zt in enumerate(z):
        x = PHI * x + sq * rng.standard_normal(n_particles)
        lw = c * (zt - x) ** 2
        w = np.exp(lw - lw.max())
        w /= w.sum()
        est[t] = w @ x
        cs = np.cumsum(w)
        cs[-1] = 1.0
        x = x[np.searchsorted(cs, grid + rng.random() / n_particles)]
    return est


def particles_python() -> str | None:
    for cand in (os.environ.get("PARTICLES_PYTHON"), "/work/venvs/particles/bin/python"):
        if cand and Path(cand).exists():
            return cand
    try:
        import particles  # noqa: F401
    except ImportError:
        return None
    return sys.executable


def run_particles(z: np.ndarray, n_particles: int, runs: int) -> tuple[float, np.ndarray, str]:
    py = particles_python()
    if py is None:
        raise FileNotFoundError
    tmp = Path(tempfile.mkdtemp())
    try:
        np.save(tmp / "z.npy", z)
        out = subprocess.run(
            [
                py,
                "-c",
                PARTICLES_CHILD,
                str(tmp / "z.npy"),
                str(n_particles),
                str(runs),
                str(tmp / "est.npy"),
                str(PHI),
                str(Q),
                str(R),
            ],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        info = json.loads(out.strip().splitlines()[-1])
        return float(info["time"]), np.load(tmp / "est.npy"), py
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


def bench_pf(args: argparse.Namespace) -> None:
    import imunoise

    n, npart = args.pf_steps, args.particles
    work = n * npart
    z = simulate(n, seed=1)
    model = imunoise.StateSpace.ar([PHI], q=Q, r=R)
    exact = imunoise.KalmanFilter(model).filter(z).x[:, 0]
    pf = imunoise.ParticleFilter(model, npart, resampler="systematic", ess_threshold=1.0, seed=0)
    t_ours, res = best_time(lambda: pf.filter(z), args.runs)
    t_np, est_np = best_time(lambda: numpy_pf(z, npart, 0), args.runs)
    print(f"\nbootstrap particle filter: AR(1) phi={PHI}, Q=R={Q}, {npart} particles, {n} steps,")
    print("systematic resampling every step; best of runs; rms = distance to the exact KF mean")
    print(f"  {'tool':34s} {'time':>9s} {'particle-steps/s':>17s} {'imunoise is':>12s} {'rms':>8s}")
    ours_rate = work / t_ours
    print(
        f"  {'imunoise ParticleFilter':34s} {t_ours:8.3f}s {ours_rate:17.3g} {'':>12s} "
        f"{rms(res.x[:, 0], exact):8.4f}"
    )
    print(
        f"  {'numpy vectorised + searchsorted':34s} {t_np:8.3f}s {work / t_np:17.3g} "
        f"{t_np / t_ours:11.1f}x {rms(est_np, exact):8.4f}"
    )
    try:
        t_pk, est_pk, py = run_particles(z, npart, args.peer_runs)
    except FileNotFoundError:
        print(
            "  particles: not found (no $PARTICLES_PYTHON, no /work/venvs/particles, not "
            "importable here); skipped"
        )
    except subprocess.CalledProcessError as e:
        print(f"  particles: failed in {e.cmd[0]}: {e.stderr.strip().splitlines()[-1:]}")
    else:
        print(
            f"  {'particles SMC (Bootstrap)':34s} {t_pk:8.3f}s {work / t_pk:17.3g} "
            f"{t_pk / t_ours:11.1f}x {rms(est_pk, exact):8.4f}"
        )
        print(f"    (particles run by {py}, best of {args.peer_runs})")


def bench_kf(args: argparse.Namespace) -> None:
    from statsmodels.tsa.statespace.sarimax import SARIMAX

    import imunoise

    n = args.kf_steps
    z = simulate(n, seed=2)
    kf = imunoise.KalmanFilter(imunoise.StateSpace.ar([PHI], q=Q, r=R))
    t_ours, res = best_time(lambda: kf.filter(z), max(args.runs, 5))
    mod = SARIMAX(z, order=(1, 0, 0), trend="n", measurement_error=True)
    params = np.array([PHI, R, Q])  # ar.L1, var.measurement_error, sigma2
    t_sm, sm = best_time(lambda: mod.filter(params), args.runs)
    print(f"\nKalman filter: scalar AR(1) + noise, {n} steps; best of runs")
    print(f"  {'tool':34s} {'time':>9s} {'steps/s':>17s} {'imunoise is':>12s}")
    print(f"  {'imunoise KalmanFilter':34s} {t_ours:8.4f}s {n / t_ours:17.3g}")
    print(
        f"  {'statsmodels SARIMAX.filter':34s} {t_sm:8.4f}s {n / t_sm:17.3g} {t_sm / t_ours:11.1f}x"
    )
    x_sm = np.asarray(sm.filtered_state)[0]
    print(
        f"  agreement: max |x diff| {np.max(np.abs(res.x[:, 0] - x_sm)):.2e}, "
        f"loglik {res.loglik:.6f} vs {float(sm.llf):.6f} nats"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pf-steps", type=int, default=100_000)
    ap.add_argument("--particles", type=int, default=1000)
    ap.add_argument("--kf-steps", type=int, default=1_000_000)
    ap.add_argument("--runs", type=int, default=3, help="runs per tool (best is kept)")
    ap.add_argument("--peer-runs", type=int, default=1, help="runs of the slow particles library")
    args = ap.parse_args()
    import imunoise

    print(f"imunoise {imunoise.__version__}, numpy {np.__version__}, {os.cpu_count()} CPUs")
    bench_pf(args)
    bench_kf(args)


if __name__ == "__main__":
    main()
