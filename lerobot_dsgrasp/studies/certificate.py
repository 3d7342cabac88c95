"""The certificate checked where it binds, by Monte-Carlo through the real controller objects.

Three studies on the analytic Hookean plant (sim/plant.py: the plant the guarantee is stated
for; the MuJoCo sweeps check the same controller with contact dynamics):

- corner: k = k_min, the smallest declared D, epsilon = the certified floor there, the paper's
  noise, a random contact phase, a long hold. Every tick from the latch on counts: a run
  whose true strain passes epsilon once is an exceedance.
- broad: k, D and epsilon drawn over the declared ranges (epsilon from the floor at that D to
  epsilon_max), with the effort level drifting during the hold (a ramp of up to +-2 sigma)
  and stepping (+-1 sigma, as a lift turns the wrist): exceedances, the worst excess, and
  the close time against the paper's own law and close on the same draws.
- faults: the deterministic fault streams of sim/faults.py on k_min..k_max: every run must
  end at or below epsilon plus the net's tolerance, or stop with a fault code.
- push: the object starts 1-8 mm from the fixed pad and the moving pad pushes it across a
  table whose friction resists with up to 1.5 epsilon k D, or an obstacle holds it (the push
  of docs/method.md section 4), over the broad ranges, a third of them with the effort level
  stepping half and a third all of the allowed drift low once the push begins; every tick
  counts, the push's too.
- conditions: the corner under each sensor / servo condition of issue 19
  (studies/conditions.py), from the close's first tick on.

Each run is seeded from (study seed, run index), so a study's numbers are reproducible and
its runs can be split over processes in any order.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from lerobot_dsgrasp.control import ControllerConfig, FaultCode
from lerobot_dsgrasp.sim.faults import Fault
from lerobot_dsgrasp.sim.plant import HookeanPlant

from .conditions import Condition, ConditionedSensor
from .executor import Executor, make_executor

DT = 0.02
IDLE = 0.12
CLOSE_TICKS = 2000  # a close that has neither committed nor aborted by then is ended
PUSH_CLOSE_TICKS = 10000


@dataclass(frozen=True)
class Run:
    """One close and hold on the analytic plant."""

    k: float
    diameter_m: float
    epsilon: float
    seed: int
    hold_ticks: int
    hold_law: str = "budget"
    drift_sigmas: float = 0.0  # the effort level ramps by this many sigma over the hold
    step_sigmas: float = 0.0  # and steps by this many sigma at step_tick into the hold
    step_tick: int = -1
    fault: Fault | None = None
    clearance_m: float = 0.0  # the object's distance from the fixed pad (a push)
    push_force_n: float = math.inf  # the table friction that resists it (inf: an obstacle)
    auto_diameter: bool = False  # the controller in diameter_mm: auto (base's declared range)
    push_step_sigmas: float = 0.0  # the effort level steps by this once a push has begun
    # a sensor / servo condition from the close's first tick on (studies/conditions.py)
    condition: Condition | None = None


@dataclass(frozen=True)
class Outcome:
    peak: float  # largest true strain from the latch on (fraction); 0 if never latched
    final: float  # true strain at the end
    close_ticks: int  # ticks to the commit (-1: none)
    fault_code: int
    aborted: bool


def control_for(base: ControllerConfig, run: Run) -> ControllerConfig:
    """The run's controller: `base`, or for hold_law "paper" the paper's own close and law
    (5 mm/s to the latch, the mean baseline) with base's sensor and priors."""
    if run.hold_law == "paper":
        base = dataclasses.replace(
            base,
            hold_law="paper",
            v_close_mm_s=5.0,
            v_persist_mm_s=None,
            detector=dataclasses.replace(base.detector, baseline="mean"),
        )
    return dataclasses.replace(
        base,
        epsilon_pct=run.epsilon * 100.0,
        diameter_mm="auto" if run.auto_diameter else run.diameter_m * 1e3,
        allow_below_floor=True,
    )


def simulate(base: ControllerConfig, run: Run) -> Outcome:
    cfg = control_for(base, run)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctrl = cfg.build()
    sigma = cfg.detector.noise_sigma
    rng = np.random.default_rng([run.seed, 11])
    step = cfg.v_close_mm_s * 1e-3 * DT
    warm = (cfg.detector.n_warm + 6) * step  # a warm-up closing; outside a wide net (hardware)
    gap0 = run.diameter_m + run.clearance_m + max(warm, cfg.net_tolerance_m + 6 * step)
    gap0 += rng.random() * step
    plant = HookeanPlant(
        k=run.k,
        diameter_m=run.diameter_m,
        alpha=cfg.alpha,
        sigma=sigma if run.condition is None else 0.0,
        i_idle=IDLE,
        gap0_m=gap0,
        seed=int(rng.integers(2**31)),
        clearance_m=run.clearance_m,
        push_force_n=run.push_force_n,
    )
    fault = None if run.fault is None else dataclasses.replace(run.fault)
    io = (
        plant if run.condition is None else ConditionedSensor(plant, run.condition, sigma, run.seed)
    )
    s = ctrl.state
    peak, t, end = 0.0, 0, None
    # a push near its bound crawls (docs/method.md section 4): its close may take this long
    cap = PUSH_CLOSE_TICKS if run.clearance_m > 0.0 else CLOSE_TICKS
    while end is None or t < end:
        gap, effort = plant.read() if io is plant else io.read(ctrl.detector.crossed)
        if s.committed and end is not None:
            into = t - (end - run.hold_ticks)
            effort += run.drift_sigmas * sigma * min(1.0, into / max(run.hold_ticks, 1))
            if 0 <= run.step_tick <= into:
                effort += run.step_sigmas * sigma
        if s.push_tick is not None:
            effort += run.push_step_sigmas * sigma
        if fault is not None:
            gap, effort = fault.apply(t, gap, effort)
        io.advance(ctrl.step(gap, effort))
        t += 1
        if s.latched or run.clearance_m > 0.0:  # a push strains the object before its latch
            peak = max(peak, plant.true_strain)
        if end is None and (s.committed or s.aborted or t > cap):
            end = t + (run.hold_ticks if s.committed else 0)
    return Outcome(
        peak,
        plant.true_strain,
        -1 if s.commit_tick is None else s.commit_tick + 1,
        int(s.fault_code),
        bool(s.aborted),
    )


# -- the designs --------------------------------------------------------------------------------
def corner_runs(base: ControllerConfig, n: int, hold_ticks: int, seed: int = 0) -> list[Run]:
    d = base.min_diameter_mm * 1e-3
    floor = dataclasses.replace(base, diameter_mm=d * 1e3, allow_below_floor=True).build().floor
    return [Run(base.k_min_n_per_m, d, floor, seed * 10**7 + i, hold_ticks) for i in range(n)]


def condition_runs(
    base: ControllerConfig, n: int, hold_ticks: int, condition: Condition, seed: int = 5
) -> list[Run]:
    """The corner's runs (k_min, the smallest D, epsilon = the certified floor) under one
    sensor / servo condition, from the close's first tick on."""
    return [
        dataclasses.replace(r, condition=condition) for r in corner_runs(base, n, hold_ticks, seed)
    ]


def broad_runs(
    base: ControllerConfig, n: int, hold_ticks: int, seed: int = 1, epsilon_max: float = 0.03
) -> list[Run]:
    rng = np.random.default_rng([seed, 23])
    floors: dict[float, float] = {}
    runs = []
    for i in range(n):
        k = float(rng.uniform(base.k_min_n_per_m, base.k_max_n_per_m))
        d_mm = float(np.round(rng.uniform(base.min_diameter_mm, base.max_diameter_mm), 1))
        if d_mm not in floors:
            cfg = dataclasses.replace(base, diameter_mm=d_mm, allow_below_floor=True)
            floors[d_mm] = cfg.build().floor
        eps = float(rng.uniform(floors[d_mm], max(epsilon_max, floors[d_mm])))
        runs.append(
            Run(
                k,
                d_mm * 1e-3,
                eps,
                seed * 10**7 + i,
                hold_ticks,
                drift_sigmas=float(rng.uniform(-2.0, 2.0)),
                step_sigmas=float(rng.choice([-1.0, 1.0])),
                step_tick=int(rng.integers(hold_ticks // 4, max(hold_ticks // 4 + 1, hold_ticks))),
            )
        )
    return runs


def push_runs(
    base: ControllerConfig, n: int, hold_ticks: int, seed: int = 3, epsilon_max: float = 0.03
) -> list[Run]:
    """Broad draws with a push: 1-8 mm to the fixed pad, table friction up to 1.5 eps k_min D
    (beyond what epsilon allows at k_min), one run in ten against an obstacle, every other
    run with the controller in auto mode (its epsilon from the floor at D_min), and in a third
    of the runs each an effort level that steps half or all of the drift the push's bound
    allows for low once the push begins (none with the ideal model and no push_drift_sigmas)."""
    broad = broad_runs(base, n, hold_ticks, seed, epsilon_max)
    rng = np.random.default_rng([seed, 29])
    # the level steps by up to the drift the push allows for (the admitted model's, or the
    # push's own push_drift_sigmas): none, half of it or all of it
    drift = max(base.admitted.drift_sigmas, base.push_drift_sigmas)
    sizes = [0.0, -0.5 * drift, -drift]
    steps = np.random.default_rng([seed, 31]).choice(sizes, size=len(broad))
    at_min = dataclasses.replace(base, diameter_mm="auto", allow_below_floor=True)
    floor_auto = at_min.build().floor
    runs = []
    for r in broad:
        force = r.epsilon * base.k_min_n_per_m * r.diameter_m * float(rng.uniform(0.0, 1.5))
        auto = len(runs) % 2 == 1
        runs.append(
            dataclasses.replace(
                r,
                epsilon=max(r.epsilon, floor_auto) if auto else r.epsilon,
                clearance_m=float(rng.uniform(1e-3, 8e-3)),
                push_force_n=math.inf if rng.random() < 0.1 else force,
                auto_diameter=auto,
                push_step_sigmas=float(steps[len(runs)]),
            )
        )
    return runs


FAULT_STREAMS = (
    Fault("spike", start=4, size=1.0),
    Fault("spike", start=3, size=1e300),
    Fault("spike", start=20, size=-0.05),
    Fault("spike", start=30, size=0.5),
    Fault("stuck", start=22, ticks=12),
    Fault("stuck", start=30, ticks=60),
    Fault("drift", start=30, ticks=300, size=-0.006),
    Fault("step", start=40, size=-0.003),
    Fault("sign_flip", start=28, ticks=4),
    Fault("zero", start=28, ticks=6),
    Fault("zero", start=10, ticks=10**6),
    Fault("repeat", start=15),
    Fault("gap_jump", start=24, size=-0.5e-3),
    Fault("gap_jump", start=24, size=0.5e-3),
    Fault("missing", start=24, ticks=3, size=1.0),
    Fault("missing", start=24, ticks=3, size=-1.0),
    Fault("mirror", start=0, size=IDLE),
)


def fault_runs(
    base: ControllerConfig, seeds: int, hold_ticks: int, law: str = "budget"
) -> list[Run]:
    d = base.min_diameter_mm * 1e-3
    eps = max(
        base.epsilon,
        dataclasses.replace(base, diameter_mm=d * 1e3, allow_below_floor=True).build().floor,
    )
    return [
        Run(k, d, eps, 1000 * j + i, hold_ticks, hold_law=law, fault=f)
        for j, f in enumerate(FAULT_STREAMS)
        for k in (base.k_min_n_per_m, 2 * base.k_min_n_per_m, base.k_max_n_per_m)
        for i in range(seeds)
    ]


# -- running them -------------------------------------------------------------------------------
def run_all(
    base: ControllerConfig,
    runs: list[Run],
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
    executor: Executor | None = None,
) -> list[Outcome]:
    """Every run's outcome, in order: on `executor` (studies.executor: a local pool or a Ray
    cluster, entered by the caller), else on `workers` local processes when > 1."""
    if executor is None:
        with make_executor("local", max(1, workers)) as ex:
            return run_all(base, runs, ex.workers, progress, ex)
    size = max(1, len(runs) // (max(1, executor.workers) * 20))
    chunks = list(_chunks(runs, size))
    done: list[list[Outcome] | None] = [None] * len(chunks)
    for i, res in executor.imap_unordered(_simulate_chunk, [(base, c) for c in chunks]):
        done[i] = res
        if progress:
            progress(len(res))
    return [o for chunk in done for o in chunk]


def _simulate_chunk(base: ControllerConfig, runs: list[Run]) -> list[Outcome]:
    return [simulate(base, r) for r in runs]


def _chunks(items: list, size: int) -> Iterator[list]:
    for i in range(0, len(items), size):
        yield items[i : i + size]


@dataclass(frozen=True)
class Summary:
    runs: int
    exceed: int  # runs whose true strain passed the bound after the latch
    worst_excess: float  # max(peak - bound), fraction (negative: every run below)
    aborted: int
    mean_close_ticks: float
    upper_95: float  # one-sided 95 % upper bound on the per-run exceedance probability
    mean_final_over_bound: float  # mean final true strain / bound of the runs that held

    def line(self) -> str:
        return (
            f"{self.runs} runs, {self.exceed} above the bound (95 % upper bound on the risk "
            f"{self.upper_95:.2g}), worst excess {self.worst_excess * 100:+.3f} %, "
            f"{self.aborted} aborted, mean close {self.mean_close_ticks:.1f} ticks, held at "
            f"{self.mean_final_over_bound:.0%} of the bound on average"
        )


def summarize(
    runs: Iterable[Run],
    outcomes: Iterable[Outcome],
    bound: Callable[[Run], float] = lambda r: r.epsilon,
) -> Summary:
    runs, outcomes = list(runs), list(outcomes)
    excess = [o.peak - bound(r) for r, o in zip(runs, outcomes, strict=True)]
    closes = [o.close_ticks for o in outcomes if o.close_ticks > 0]
    n, k = len(runs), sum(e > 0 for e in excess)
    held = [o.final / bound(r) for r, o in zip(runs, outcomes, strict=True) if not o.aborted]
    return Summary(
        runs=n,
        exceed=k,
        worst_excess=max(excess) if excess else math.nan,
        aborted=sum(o.aborted for o in outcomes),
        mean_close_ticks=float(np.mean(closes)) if closes else math.nan,
        upper_95=clopper_pearson_upper(k, n),
        mean_final_over_bound=float(np.mean(held)) if held else math.nan,
    )


def clopper_pearson_upper(k: int, n: int, confidence: float = 0.95) -> float:
    """One-sided upper confidence bound on a binomial rate (exact; 3/n for k = 0 roughly)."""
    if n == 0:
        return 1.0
    if k >= n:
        return 1.0
    lo, hi = k / n, 1.0
    for _ in range(100):  # P(X <= k | p) = 1 - confidence, decreasing in p
        mid = 0.5 * (lo + hi)
        if _binom_cdf(k, n, mid) > 1.0 - confidence:
            lo = mid
        else:
            hi = mid
    return hi


def _binom_cdf(k: int, n: int, p: float) -> float:
    log_terms = [
        math.lgamma(n + 1)
        - math.lgamma(i + 1)
        - math.lgamma(n - i + 1)
        + (i * math.log(p) if i else 0.0)
        + ((n - i) * math.log1p(-p) if n - i else 0.0)
        for i in range(k + 1)
    ]
    m = max(log_terms)
    return math.exp(m) * sum(math.exp(t - m) for t in log_terms)


def fault_bound(base: ControllerConfig) -> Callable[[Run], float]:
    """epsilon plus the net's tolerance at the run's D: what a fault may reach at most."""

    def bound(r: Run) -> float:
        tol = dataclasses.replace(base, diameter_mm=r.diameter_m * 1e3).net_tolerance_m
        return r.epsilon + tol / r.diameter_m

    return bound


def fault_table(runs: list[Run], outcomes: list[Outcome], bound) -> list[dict]:
    """Per fault stream: runs, worst peak against the bound, how they ended."""
    rows: dict[str, dict] = {}
    for r, o in zip(runs, outcomes, strict=True):
        f = r.fault
        key = f"{f.kind} @{f.start} x{f.ticks} size {f.size:g}"
        row = rows.setdefault(
            key, {"fault": key, "runs": 0, "worst_margin_pct": -math.inf, "held": 0, "aborted": {}}
        )
        row["runs"] += 1
        row["worst_margin_pct"] = max(row["worst_margin_pct"], (o.peak - bound(r)) * 100)
        if o.aborted:
            name = FaultCode(o.fault_code).name
            row["aborted"][name] = row["aborted"].get(name, 0) + 1
        else:
            row["held"] += 1
    return list(rows.values())
