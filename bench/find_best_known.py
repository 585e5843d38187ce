"""The long search behind the best-known residuals of the benchmark set (``bench/fit_cases``).

Run once (in the background; it takes minutes per case)::

    nohup .venv/bin/python bench/find_best_known.py --budget 360 > find_best_known.log 2>&1 &

For every case it runs, within a time budget:

1. ``kl.fit`` with many starts (``n_starts=300`` by default) over several seeds;
2. an independent peer in plain NumPy/SciPy: SciPy ``least_squares`` (MINPACK LM, forward
   differences) over softmax-gap knot variables, ``gap_j = eps + (1 - (n+1) eps) softmax(z)_j``
   (``z_0 = 0``; knots ordered and at least ``eps`` of the domain apart, as ``kl.fit``'s default
   ``eps = 1e-3``), the coefficients solved linearly for each knot vector (variable projection:
   ``numpy.linalg.lstsq`` on ``scipy.interpolate.BSpline.design_matrix``; for a NURBS the inner
   solve is ``kl.fixed_knot_fit(..., rational=True)`` on the true residual). Starts: equidistant,
   FITPACK's knots, random Dirichlet gaps, then an iterated local search (perturb one of the
   best five optima: jitter every ``z`` or move one or two knots anywhere) until the budget ends;
3. ``kl.fit(knots0=<the best so far>)`` as a last refinement.

Every candidate is re-scored with ``kl.fixed_knot_fit`` on its interior knots; the best is the
record. It also measures the default call ``kl.fit(t, y, n_knots=n, degree=d, rational=r,
rng=s)`` for ``s = 0..4`` (rss; seconds: min of repeats) and FITPACK at the same count
(``knotlab.fitting.fitpack.fitpack_reference``: ``splrep``/``splprep`` with the smoothing
bisected to give that count, then the least-squares fit on those knots). Writes ``bench/fit_cases/
best_known/<case>.json`` atomically; a rerun never replaces a better best with a worse one.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import re
import shlex
import sys
import time
from pathlib import Path

import numpy as np
from scipy.interpolate import BSpline
from scipy.optimize import least_squares

import knotlab as kl
from knotlab.fitting.fitpack import fitpack_reference

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fit_cases as fc

EPS = fc.EPS


def log(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def as2d(y: np.ndarray) -> np.ndarray:
    return y[:, None] if y.ndim == 1 else y


def rss_fixed(t, y, knots, degree, rational) -> float:
    """rss of ``kl.fixed_knot_fit`` on interior ``knots`` (inf if it refuses them)."""
    try:
        c = kl.fixed_knot_fit(t, y, np.asarray(knots, dtype=float), degree=degree,
                              rational=rational)
    except ValueError:
        return np.inf
    return float(np.sum((c.evaluate(t) - as2d(y)) ** 2))


# --------------------------------------------------------------------------------------------
# the independent peer: least_squares over softmax gaps, coefficients by lstsq
# --------------------------------------------------------------------------------------------
class Softgap:
    """Interior knots ``(n,)`` from ``z (n,)``: ordered, gaps >= eps of ``[a, b]``."""

    def __init__(self, a: float, b: float, n: int, eps: float = EPS):
        self.a, self.w, self.n, self.eps = a, b - a, n, eps
        self.free = 1.0 - (n + 1) * eps

    def knots(self, z: np.ndarray) -> np.ndarray:
        v = np.concatenate([[0.0], z])
        e = np.exp(v - v.max())
        gaps = self.eps + self.free * e / e.sum()
        return self.a + self.w * np.cumsum(gaps)[: self.n]

    def z(self, knots: np.ndarray) -> np.ndarray:
        th = np.clip((np.sort(np.asarray(knots, float)) - self.a) / self.w, 0.0, 1.0)
        g = (np.diff(np.concatenate([[0.0], th, [1.0]])) - self.eps) / self.free
        g = np.maximum(g, 1e-10)
        return np.log(g[1:]) - np.log(g[0])


class Peer:
    """Variable projection residuals ``r(z)`` for one case."""

    def __init__(self, t, y, degree, n, rational):
        order = np.argsort(t, kind="stable")
        self.t, self.y = t[order], as2d(y)[order]
        self.degree, self.n, self.rational = degree, n, rational
        self.a, self.b = float(self.t[0]), float(self.t[-1])
        self.map = Softgap(self.a, self.b, n)
        self.bad = np.full(self.y.size, 1e3 * np.sqrt(np.mean(self.y**2)) + 1e3)
        self.nfev = 0

    def residual_knots(self, knots: np.ndarray) -> np.ndarray:
        self.nfev += 1
        d = self.degree
        if self.rational:
            try:
                c = kl.fixed_knot_fit(self.t, self.y, knots, degree=d, rational=True)
            except ValueError:
                return self.bad
            return (c.evaluate(self.t) - self.y).ravel()
        full = np.concatenate([[self.a] * (d + 1), knots, [self.b] * (d + 1)])
        basis = BSpline.design_matrix(self.t, full, d).toarray()
        coef, *_ = np.linalg.lstsq(basis, self.y, rcond=None)
        return (basis @ coef - self.y).ravel()

    def residual(self, z: np.ndarray) -> np.ndarray:
        return self.residual_knots(self.map.knots(z))

    def local(self, z0: np.ndarray, iterations: int) -> tuple[float, np.ndarray]:
        """One LM run from ``z0`` of at most ``iterations`` Jacobians: (rss, interior knots)."""
        # SciPy's "lm" with a finite-difference Jacobian caps the iterations at max_nfev
        sol = least_squares(self.residual, z0, method="lm", ftol=1e-10, xtol=1e-10,
                            gtol=1e-12, max_nfev=iterations)
        return float(2.0 * sol.cost), self.map.knots(sol.x)


def _distinct_top(found: list, k: int, tol: float = 1e-6) -> list:
    out = []
    for rss, kn, *rest in sorted(found, key=lambda f: f[0]):
        if all(np.max(np.abs(kn - o[1])) > tol * (kn.max() - kn.min() + 1) for o in out):
            out.append((rss, kn, *rest))
        if len(out) >= k:
            break
    return out


SCOUT = 150  # LM iterations of a scouting run
REFINE = {False: 3000, True: 400}  # ... and of a refinement (B-spline, NURBS)


def peer_search(peer: Peer, budget: float, rng: np.random.Generator,
                first: list[np.ndarray]) -> tuple[list, int]:
    """Multistart, then iterated local search; ``[(rss, knots)]`` of the runs, #runs.

    The starts ``first`` are refined (``REFINE`` LM iterations: knots that cluster at the
    minimum gap are reached slowly); half the budget: scouting runs (``SCOUT`` iterations) from
    random Dirichlet gaps; then the best six distinct scouts are refined; the
    rest of the budget: perturb one of the best three refined optima (jitter every ``z``, or
    move one or two knots anywhere), scout, and refine the scout if it comes within 2 % of the
    best.
    """
    t0 = time.perf_counter()
    n = peer.n
    scouts: list = []
    firsts = [peer.local(peer.map.z(kn), REFINE[peer.rational]) for kn in first]
    runs = len(first)
    alphas = (0.5, 1.0, 2.0, 5.0)
    while time.perf_counter() - t0 < 0.5 * budget:
        g = rng.dirichlet(np.full(n + 1, alphas[runs % len(alphas)]))
        scouts.append(peer.local(np.log(np.maximum(g[1:], 1e-10))
                                 - np.log(max(g[0], 1e-10)), SCOUT))
        runs += 1
    refined = firsts + [peer.local(peer.map.z(kn), REFINE[peer.rational])
                        for _, kn in _distinct_top(scouts, 6)]
    runs += len(refined)
    while time.perf_counter() - t0 < budget:
        top = _distinct_top(refined, 3)
        _, kn = top[int(rng.integers(len(top)))][:2]
        if rng.random() < 0.5:
            z0 = peer.map.z(kn) + rng.normal(0.0, 0.3, n)
        else:
            kn = kn.copy()
            for j in rng.choice(n, size=min(n, int(rng.integers(1, 3))), replace=False):
                kn[j] = rng.uniform(peer.a, peer.b)
            z0 = peer.map.z(np.sort(kn))
        rss, kn = peer.local(z0, SCOUT)
        runs += 1
        if rss < 1.02 * top[0][0]:
            refined.append(peer.local(peer.map.z(kn), REFINE[peer.rational]))
            runs += 1
    return refined + scouts, runs


# --------------------------------------------------------------------------------------------
# FITPACK at the same count
# --------------------------------------------------------------------------------------------
def fitpack(t, y, case) -> dict:
    """FITPACK's knots for the count (knotlab.fitting.fitpack) and the fits on them."""
    try:
        ref = fitpack_reference(t, y, case.n_knots, degree=case.degree)
    except ValueError as exc:
        return {"how": f"fitpack_reference refused: {exc}"}
    out = {"how": "knotlab.fitting.fitpack.fitpack_reference (splrep/splprep, s bisected)",
           "n_knots": int(ref["n_knots"]), "s": float(ref["s"]),
           "interior_knots": np.asarray(ref["knots"]).tolist(), "rss": float(ref["rss"])}
    if case.rational and ref["n_knots"] == case.n_knots:
        out["rss_nurbs_on_fitpack_knots"] = rss_fixed(t, y, ref["knots"], case.degree, True)
    return out


# --------------------------------------------------------------------------------------------
# one case
# --------------------------------------------------------------------------------------------
def default_calls(t, y, case, repeats, clock=time.perf_counter) -> dict:
    """The default call at ``rng=0..4``: rss, seconds (min of ``repeats`` on ``clock``)."""
    rss, secs, knots = [], [], []
    for s in range(5):
        times = []
        for _ in range(repeats):
            t0 = clock()
            r = kl.fit(t, y, n_knots=case.n_knots, degree=case.degree, rational=case.rational,
                       rng=s)
            times.append(clock() - t0)
        rss.append(float(r.rss))
        secs.append(min(times))
        knots.append(np.asarray(r.free_knots, float).tolist())
    return {"call": f"kl.fit(t, y, n_knots={case.n_knots}, degree={case.degree}, "
                    f"rational={case.rational}, rng=s)",
            "rng": list(range(5)), "rss": rss, "interior_knots": knots,
            "median": float(np.median(rss)),
            "min": float(min(rss)), "max": float(max(rss)),
            "seconds_min_of_repeats": secs, "repeats": repeats,
            "load_average": list(os.getloadavg())}


def min_gap(t, knots) -> float:
    """The smallest gap of interior ``knots`` (the ends of ``[t.min(), t.max()]`` included) as a
    fraction of the domain."""
    return float((np.diff(np.concatenate([[t.min()], knots, [t.max()]])) / np.ptp(t)).min())


def _credit_default(rec: dict, t, y, case, command: str) -> None:
    """A default call of ``rec["default"]`` that beats the record is the new best known (a
    record is the best that any method found, the default call included); lower by more
    than rounding (a relative 1e-9), so the same optimum keeps its provenance."""
    d = rec["default"]
    for s, knots in zip(d["rng"], d["interior_knots"], strict=True):
        r = rss_fixed(t, y, knots, case.degree, case.rational) if fc.feasible(t, knots) \
            else np.inf
        if r < rec["best"]["rss"] * (1 - 1e-9):
            rec["best"] = {"rss": r, "interior_knots": list(knots),
                           "method": f"the default call kl.fit(rng={s})",
                           "min_gap": min_gap(t, knots), "command": command,
                           "date": dt.datetime.now().isoformat(timespec="seconds")}
            rec["top"] = sorted([{"rss": r, "interior_knots": list(knots),
                                  "method": rec["best"]["method"]}, *rec["top"]],
                                key=lambda c: c["rss"])[:5]
            log(f"{case.name}: the default call with rng={s} beats the record: {r:.7g}")


def run_case(case, args, command) -> dict:
    t_case = time.perf_counter()
    t, y = case.load()
    d, n, rat = case.degree, case.n_knots, case.rational
    cands: list = []  # (rss by fixed_knot_fit, knots, method)
    methods: dict = {}

    def add(knots, method):
        # the records' feasible set is kl.fit's (fc.feasible): a candidate outside it (a
        # peer's knots closer than EPS) scores inf
        r = rss_fixed(t, y, knots, d, rat) if fc.feasible(t, knots) else np.inf
        cands.append((r, np.asarray(knots, float), method))
        return r

    log(f"{case.name}: m={t.size} degree={d} n_knots={n} rational={rat}")
    default = default_calls(t, y, case, args.repeats)
    log(f"  default: median {default['median']:.7g} [{default['min']:.7g}, {default['max']:.7g}]"
        f" {np.median(default['seconds_min_of_repeats']):.3f} s/fit")

    fp = fitpack(t, y, case)
    fk = None
    if fp.get("n_knots") == n:
        fk = np.asarray(fp["interior_knots"])
        if rat:
            cands.append((fp["rss_nurbs_on_fitpack_knots"], fk,
                          "kl.fixed_knot_fit on FITPACK knots"))
    log(f"  FITPACK: {fp.get('n_knots')} knots, rss {fp.get('rss')}")

    # 1. kl.fit with many starts
    t_kl = time.perf_counter()
    for s in range(args.seeds):
        if time.perf_counter() - t_kl > args.kl_budget:
            break
        t0 = time.perf_counter()
        r = kl.fit(t, y, n_knots=n, degree=d, rational=rat, rng=1000 + s, n_starts=args.starts)
        name = f"kl.fit(n_starts={args.starts}, rng={1000 + s})"
        fixed = add(r.free_knots, name)
        methods[name] = {"rss_fit": float(r.rss), "rss_fixed_knot_fit": fixed,
                         "seconds": time.perf_counter() - t0}
        log(f"  {name}: {r.rss:.7g} (fixed_knot_fit {fixed:.7g}) "
            f"{time.perf_counter() - t0:.1f} s")

    # 2. the SciPy peer
    peer = Peer(t, y, d, n, rat)
    first = [np.linspace(peer.a, peer.b, n + 2)[1:-1]]
    if fk is not None:
        first.append(np.asarray(fk))
    rng = np.random.default_rng(args.peer_seed)
    t0 = time.perf_counter()
    if rat:  # good B-spline knots are good NURBS starts: a short B-spline peer first
        bpeer = Peer(t, y, d, n, False)
        bfound, _ = peer_search(bpeer, 0.15 * args.budget, rng, first)
        first = first + [kn for _, kn in _distinct_top(bfound, 3)]
    found, runs = peer_search(peer, args.budget - (time.perf_counter() - t0), rng, first)
    name = f"scipy least_squares softmax-gap multistart (seed {args.peer_seed})"
    best_peer = None
    for rss_p, kn in _distinct_top(found, 8):
        fixed = add(kn, name)
        best_peer = fixed if best_peer is None else min(best_peer, fixed)
        if not rat and np.isfinite(fixed) and abs(fixed - rss_p) > 1e-8 * rss_p:
            log(f"  note: peer rss {rss_p:.12g} vs fixed_knot_fit {fixed:.12g}")
    methods[name] = {"rss": best_peer, "local_runs": runs, "evaluations": peer.nfev,
                     "seconds": time.perf_counter() - t0}
    log(f"  peer: {best_peer:.7g} from {runs} local runs, {time.perf_counter() - t0:.0f} s")

    # 3. kl.fit from the best so far
    top = min(cands, key=lambda c: c[0])
    try:
        r = kl.fit(t, y, n_knots=n, degree=d, rational=rat, rng=0, n_starts=1,
                   knots0=top[1])
        name = f"{top[2]}, then kl.fit(n_starts=1, knots0=its knots)"
        fixed = rss_fixed(t, y, r.free_knots, d, rat)
        methods["kl.fit(n_starts=1, knots0=best)"] = {
            "rss_fit": float(r.rss), "rss_fixed_knot_fit": fixed, "from": top[2]}
        if fixed < top[0] and fc.feasible(t, r.free_knots):  # credited only if it helped
            cands.append((fixed, np.asarray(r.free_knots, float), name))
    except ValueError as exc:
        log(f"  knots0 refinement refused: {exc}")

    finite = [c for c in cands if np.isfinite(c[0])]
    best = min(finite, key=lambda c: c[0])
    now = dt.datetime.now().isoformat(timespec="seconds")
    rec = {
        "case": case.name, "m": int(t.size), "degree": d, "n_knots": n, "rational": rat,
        "source": case.source,
        "best": {"rss": best[0], "interior_knots": best[1].tolist(), "method": best[2],
                 "min_gap": min_gap(t, best[1]), "command": command, "date": now},
        "top": [{"rss": c[0], "interior_knots": c[1].tolist(), "method": c[2]}
                for c in _distinct_top(finite, 5)],
        "methods": methods, "default": default, "fitpack": fp,
        "command": command, "date": now, "seconds": time.perf_counter() - t_case,
        "load_average_end": list(os.getloadavg()),
    }
    ratio = default["median"] / best[0]
    log(f"  best {best[0]:.7g} by {best[2]}; default median / best = {ratio:.3f}; "
        f"{rec['seconds']:.0f} s")
    return rec


def merge(old: dict | None, new: dict) -> dict:
    """The new record, keeping the old best (and its provenance) if it is better.

    ``runs`` lists every run's command, date, seconds, best rss and per-method figures.
    """
    def summary(rec):
        return {**{k: rec[k] for k in ("command", "date", "seconds", "methods")},
                "best_rss": rec["best"]["rss"]}

    runs = [] if old is None else old.get("runs", [summary(old)])
    new["runs"] = [*runs, summary(new)]
    if old is not None and old["best"]["rss"] < new["best"]["rss"]:
        new["best"] = old["best"]
        new["top"] = sorted(old["top"] + new["top"], key=lambda c: c["rss"])[:5]
    return new


def write_json(path: Path, rec: dict) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(rec, indent=1) + "\n", encoding="utf-8")
    tmp.replace(path)


def table(cases) -> str:
    """The Markdown table of the recorded figures (no search)."""
    lines = ["| case | degree | knots | m | rational | best known rss | found by | default "
             "median / best | default spread / best | s per default fit | FITPACK rss |",
             "|---|---:|---:|---:|---|---:|---|---:|---|---:|---:|"]
    for c in cases:
        b = c.best_known()
        if b is None:
            lines.append(f"| {c.name} | {c.degree} | {c.n_knots} | | {c.rational} | (no record) "
                         "| | | | | |")
            continue
        r, d, f = b.record, b.record["default"], b.record["fitpack"]
        method = (re.sub(r" \(seed \d+\)", "", b.method)
                  .replace("scipy least_squares softmax-gap multistart", "SciPy peer")
                  .replace(", then kl.fit(n_starts=1, knots0=its knots)", " + kl.fit(knots0)"))
        fp = f"{f['rss']:.6g}" if "rss" in f else f["how"]
        if f.get("n_knots", c.n_knots) != c.n_knots:
            fp += f" ({f['n_knots']} knots: FITPACK skips {c.n_knots})"
        if "rss_nurbs_on_fitpack_knots" in f:
            fp += f" (NURBS on its knots {f['rss_nurbs_on_fitpack_knots']:.6g})"
        lines.append(
            f"| {c.name} | {c.degree} | {c.n_knots} | {r['m']} | {c.rational} | {b.rss:.6g} | "
            f"{method} | {d['median'] / b.rss:.3f} | {d['min'] / b.rss:.3f}-"
            f"{d['max'] / b.rss:.3f} | {np.median(d['seconds_min_of_repeats']):.3f} | {fp} |")
    loads = [c.best_known().record["default"]["load_average"][0] for c in cases
             if c.best_known() is not None]
    if loads:
        lines.append(f"\nDefault calls timed at 1-minute load average {min(loads):.1f}-"
                     f"{max(loads):.1f} (2 cores); seconds: min of repeats, median over rng=0..4.")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default="", help="comma-separated case names (default: all)")
    ap.add_argument("--budget", type=float, default=360.0, help="seconds of the SciPy peer")
    ap.add_argument("--starts", type=int, default=300, help="n_starts of the kl.fit searches")
    ap.add_argument("--seeds", type=int, default=3, help="kl.fit seeds (1000, 1001, ...)")
    ap.add_argument("--kl-budget", type=float, default=240.0,
                    help="no new kl.fit seed after this many seconds")
    ap.add_argument("--peer-seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3, help="timing repeats of a default call")
    ap.add_argument("--table", action="store_true",
                    help="print the recorded figures as a Markdown table; no search")
    ap.add_argument("--refresh", action="store_true",
                    help="re-measure only the default calls and FITPACK of the recorded cases; "
                         "no search")
    args = ap.parse_args(argv)
    names = [s for s in args.cases.split(",") if s]
    try:
        cases = [fc.case(s) for s in names] if names else list(fc.CASES)
    except KeyError as exc:
        print(f"find_best_known: {exc.args[0]}", file=sys.stderr)
        return 2
    if args.table:
        print(table(cases))
        return 0
    command = shlex.join([".venv/bin/python", "bench/find_best_known.py",
                          *(argv if argv is not None else sys.argv[1:])])
    x, yt = kl.data.titanium()  # compile / load the numba kernels before any timing
    kl.fit(x, yt, n_knots=5, rational=False, rng=0)
    kl.fit(x, yt, n_knots=5, rational=True, rng=0)
    if args.refresh:
        for case in cases:
            rec = json.loads(case.record_path.read_text(encoding="utf-8"))
            t, y = case.load()
            rec["default"] = default_calls(t, y, case, args.repeats)
            rec["default"]["command"] = command
            rec["fitpack"] = fitpack(t, y, case)
            rec["fitpack"]["command"] = command
            _credit_default(rec, t, y, case, command)
            write_json(case.record_path, rec)
            d = rec["default"]
            log(f"{case.name}: default median {d['median']:.7g}, "
                f"{np.median(d['seconds_min_of_repeats']):.3f} s/fit, load {d['load_average']}; "
                f"FITPACK {rec['fitpack'].get('n_knots')} knots, rss {rec['fitpack'].get('rss')}")
        return 0
    fc.RECORDS.mkdir(exist_ok=True)
    t_all = time.perf_counter()
    for case in cases:
        rec = run_case(case, args, command)
        old = (json.loads(case.record_path.read_text(encoding="utf-8"))
               if case.record_path.exists() else None)
        write_json(case.record_path, merge(old, rec))
    log(f"done: {len(cases)} cases in {time.perf_counter() - t_all:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
