"""The LP method (paper Sec. IV-C): max-coverage MILP, its relaxation, Algorithm 1, duty-cycle LP.

Read top to bottom:

1. **Candidates** ``m = (position, orientation)``: positions on a square lattice of spacing
   ``candidate_spacing_m`` (cell centres), orientations every ``orientation_step_deg`` (default
   FoV / 2; FoV 360 has one).
2. **Coverage matrix** ``a_{i,m} = 1`` iff candidate ``m`` senses optimisation-grid point ``i``
   (eqs. 1-3: inside the sector and range), built sparse (``scipy.sparse.csc_array``), touching only
   each sector's bounding box, memory proportional to the non-zeros.
3. **Max-coverage MILP (eq. 13)**: ``max (1/P) sum_i u_i`` s.t. ``u_i <= sum_m a_{i,m} x_m``,
   ``sum_m c_m x_m <= C_budget``, ``x, u`` binary (optionally at most one configuration per
   position). Its LP relaxation gives the priority scores ``x*`` of Algorithm 1; the exact MILP
   (with a time limit, reporting the optimality gap) is an option.
4. **Algorithm 1**: greedy by marginal gain (newly covered points) per unit cost, ties broken by
   the relaxed score ``x*``, then by a second key of ours (``method.tie_break``: the configuration's
   coordinates, or a random order), neither depending on the candidate order, until no candidate
   fits the budget. Marginal gains of max
   coverage are submodular, so lazy evaluation (CELF) returns the same selection as re-evaluating
   every candidate each round; the tests check this against the plain loop.
5. **Duty cycles (eq. 14)**: ``max sum_j alpha_j f_j`` s.t. ``0 <= f_j <= f_max``,
   ``sum_j f_j <= K_avg``, ``alpha_j = sum_i a_{i,j}``: the continuous knapsack, solved greedily by
   ``alpha`` (the tests check it against ``linprog``).

Every LP/MILP solution is verified (bounds, constraints, objective recomputed from the solution,
relaxation >= integer solution) before use; a failure raises :class:`~aiotlib.errors.SolverError`
naming the instance. Solvers are HiGHS through ``scipy.optimize``.
"""

from __future__ import annotations

import heapq
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.optimize import Bounds, LinearConstraint, OptimizeWarning, linprog, milp

from aiotlib.config import LPMethodConfig, ScenarioConfig, check_candidate_spacing
from aiotlib.errors import ConfigError, SolverError, check_memory
from aiotlib.model.deployment import Deployment
from aiotlib.model.coverage import device_boxes
from aiotlib.model.geometry import EvaluationGrid, Sensor, in_sector, orientation_set, whole_cells

# ----------------------------------------------------------------------------------------------
# 1-2. Candidates and the sparse coverage matrix
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Candidates:
    """Candidate configurations ``m``: positions (metres), orientations (degrees), position ids."""

    x_m: np.ndarray
    y_m: np.ndarray
    orientation_deg: np.ndarray
    position_id: np.ndarray

    @property
    def size(self) -> int:
        return int(self.x_m.shape[0])

    def permuted(self, order: np.ndarray) -> "Candidates":
        return Candidates(self.x_m[order], self.y_m[order], self.orientation_deg[order], self.position_id[order])


def default_orientation_step_deg(fov_deg: float) -> float:
    """FoV / 2 (60 deg -> 12 orientations, 180 deg -> 4); FoV 360 -> a single orientation."""
    return 360.0 if fov_deg >= 360.0 else fov_deg / 2.0


def fine_orientation_step_deg(fov_deg: float, step_deg: float | None) -> float:
    """``method.orientation_step_deg`` where given, else :func:`default_orientation_step_deg`."""
    return default_orientation_step_deg(fov_deg) if step_deg is None else float(step_deg)


def coarse_orientation_step_deg(fov_deg: float) -> float:
    """FoV (sectors that tile the circle: 60 deg -> 6 orientations, 180 deg -> 2); FoV 360 -> one."""
    return 360.0 if fov_deg >= 360.0 else float(fov_deg)


def candidate_set(scenario: ScenarioConfig, method: LPMethodConfig) -> tuple[float, float]:
    """``(spacing_m, orientation_step_deg)`` of the candidate configurations ``m`` (the paper leaves
    D and Theta open, Sec. IV-C).

    A set ``method.candidate_spacing_m`` is used as given (orientations every
    ``method.orientation_step_deg``, or FoV / 2). With ``candidate_spacing_m`` null (the default), the
    rule: the coarse set, a ``coarse_spacing_m`` lattice (2 m) with orientations every FoV (or the
    given step), where that lattice divides the region and gives at least ``min_candidates_per_m2``
    configurations per m^2 of region, so that the densest scenario of the paper (1 device per m^2)
    still finds M >= N; else the fine set, a ``fine_spacing_m`` lattice (1 m) with orientations every
    FoV / 2 (or the given step). The rule depends on the region and the FoV, never on N, so it
    does not switch sets along a figure's density axis. On the paper's 20 m region: the coarse set
    at FoV 60 (600 configurations), the fine set at FoV 180 and 360 (1,600 and 400).
    """
    spacing, step, _ = candidate_setting(scenario, method)
    return spacing, step


def candidate_setting(scenario: ScenarioConfig, method: LPMethodConfig) -> tuple[float, float, str]:
    """:func:`candidate_set` and the setting its spacing comes from (``method.candidate_spacing_m``,
    ``method.coarse_spacing_m`` or ``method.fine_spacing_m``), for errors that name it."""
    fov, given = scenario.fov_deg, method.orientation_step_deg
    fine_step = fine_orientation_step_deg(fov, given)
    if method.candidate_spacing_m is not None:
        return float(method.candidate_spacing_m), fine_step, "method.candidate_spacing_m"
    step = coarse_orientation_step_deg(fov) if given is None else float(given)
    try:
        sites = check_candidate_spacing(scenario.region_m, method.coarse_spacing_m)
    except ConfigError:  # the coarse lattice does not divide the region (or exceeds it): the fine set
        sites = 0
    m = sites**2 * orientation_set(fov, step).size
    if sites and m >= method.min_candidates_per_m2 * scenario.region_m**2 * (1.0 - 1e-12):
        return float(method.coarse_spacing_m), step, "method.coarse_spacing_m"
    return float(method.fine_spacing_m), fine_step, "method.fine_spacing_m"


def make_candidates(region_m: float, spacing_m: float, fov_deg: float, step_deg: float | None) -> Candidates:
    """Cell-centre lattice of spacing ``spacing_m`` (which must divide ``region_m``) times the orientation set."""
    n = check_candidate_spacing(region_m, spacing_m, "spacing_m")
    axis = (np.arange(n) + 0.5) * (region_m / n)
    orients = orientation_set(fov_deg, fine_orientation_step_deg(fov_deg, step_deg))
    n_orient = orients.size
    px, py = np.meshgrid(axis, axis)  # rows y, columns x
    px, py = px.ravel(), py.ravel()
    pos = np.arange(px.size)
    return Candidates(
        x_m=np.repeat(px, n_orient),
        y_m=np.repeat(py, n_orient),
        orientation_deg=np.tile(orients, px.size),
        position_id=np.repeat(pos, n_orient),
    )


#: Most points (candidates x points of their padded sector box) one batch of :func:`coverage_matrix` tests.
COVERAGE_BATCH_POINTS = 2**20


def coverage_matrix(cands: Candidates, sensor: Sensor, grid: EvaluationGrid) -> sp.csc_array:
    """Binary ``a_{i,m}`` (P x M, CSC, uint8): candidate ``m`` senses grid point ``i`` (row-major index).

    Only each candidate's sector bounding box is tested (work <= O(P M), about M times the points
    of a box). The candidates of one orientation are tested together, in batches of at most
    ``COVERAGE_BATCH_POINTS`` box points: each box padded to the batch's largest and the padding
    masked off, so a candidate's entries are exactly those of its own box (row indices ascending).
    """
    n = grid.n_side
    h = grid.resolution_m
    iy0, iy1, ix0, ix1 = device_boxes(cands.x_m, cands.y_m, cands.orientation_deg, sensor, grid).T
    counts = np.zeros(cands.size, dtype=np.int64)
    batches = []  # (candidates, hit's candidate within the batch, hits per candidate, hit rows)
    for o in np.unique(cands.orientation_deg):
        group = np.flatnonzero(cands.orientation_deg == o)
        by, bx = int((iy1 - iy0)[group].max()), int((ix1 - ix0)[group].max())
        step = max(1, COVERAGE_BATCH_POINTS // max(1, by * bx))
        for s in range(0, group.size, step):
            g = group[s : s + step]
            ry = iy0[g, None] + np.arange(by)  # (K, by): each box's grid rows, padded to the largest
            rx = ix0[g, None] + np.arange(bx)  # (K, bx): its grid columns
            dy = ((ry + 0.5) * h - cands.y_m[g, None])[:, :, None]
            dx = ((rx + 0.5) * h - cands.x_m[g, None])[:, None, :]
            inside = in_sector(dx, dy, float(o), sensor)
            inside &= (ry < iy1[g, None])[:, :, None]  # the padding is not the box
            inside &= (rx < ix1[g, None])[:, None, :]
            k, jy, jx = np.nonzero(inside)  # candidate by candidate, each row-major
            per = np.bincount(k, minlength=g.size)
            counts[g] = per
            batches.append((g, k, per, (ry[k, jy] * n + rx[k, jx]).astype(np.int32)))
    indptr = np.concatenate(([0], np.cumsum(counts)))
    indices = np.empty(int(indptr[-1]), dtype=np.int32)
    for g, k, per, rows in batches:  # each hit at its column's start plus its rank within the column
        first = np.cumsum(per) - per
        indices[indptr[g][k] + np.arange(k.size) - first[k]] = rows
    return sp.csc_array((np.ones(indices.size, dtype=np.uint8), indices, indptr), shape=(grid.n_points, cands.size))


# ----------------------------------------------------------------------------------------------
# 3. The max-coverage model (eq. 13), its relaxation and the exact MILP
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MaxCoverageModel:
    """Plain data of eq. (13): matrix ``a`` (P x M), costs ``c`` (M,), budget, optional groups."""

    a: sp.csc_array
    cost: np.ndarray
    budget: float
    groups: np.ndarray | None = None  # group id per candidate: at most one selected per group
    name: str = "max-coverage"

    @property
    def n_points(self) -> int:
        return int(self.a.shape[0])

    @property
    def n_candidates(self) -> int:
        return int(self.a.shape[1])

    def coverage_of(self, selected: np.ndarray) -> float:
        """``(1/P) #{i : sum_{m in S} a_{i,m} >= 1}`` for a set of candidate indices."""
        if len(selected) == 0:
            return 0.0
        covered = np.asarray(self.a[:, np.asarray(selected)].sum(axis=1)).ravel() > 0
        return float(covered.mean())

    def _group_matrix(self) -> sp.csr_array | None:
        if self.groups is None:
            return None
        _, g = np.unique(self.groups, return_inverse=True)
        return sp.csr_array((np.ones(g.size), (g, np.arange(g.size))), shape=(int(g.max()) + 1, g.size))


@dataclass(frozen=True)
class RelaxationResult:
    """LP relaxation of eq. (13): scores ``x*`` (M,), ``u*`` (P,), objective (fraction of points)."""

    x: np.ndarray
    u: np.ndarray
    objective: float
    runtime_s: float


@dataclass(frozen=True)
class MILPResult:
    """Exact eq. (13): selected indices, objective, HiGHS dual bound and relative gap."""

    selected: np.ndarray
    objective: float
    dual_bound: float
    gap: float
    optimal: bool
    runtime_s: float


def _lp_matrices(model: MaxCoverageModel):
    """Variables ``[x (M), u (P)]``; rows ``-A x + u <= 0``, ``c x <= B``, group rows ``<= 1``."""
    p, m = model.n_points, model.n_candidates
    a = model.a.astype(np.float64)
    top = sp.hstack([-a, sp.eye_array(p, format="csc")], format="csr")
    rows = [top, sp.csr_array(np.concatenate([model.cost, np.zeros(p)])[None, :])]
    rhs = [np.zeros(p), np.array([model.budget], dtype=np.float64)]
    g = model._group_matrix()
    if g is not None:
        rows.append(sp.hstack([g, sp.csr_array((g.shape[0], p))], format="csr"))
        rhs.append(np.ones(g.shape[0]))
    obj = np.concatenate([np.zeros(m), -np.ones(p) / p])
    return obj, sp.vstack(rows, format="csr"), np.concatenate(rhs)


def _verify(model: MaxCoverageModel, z: np.ndarray, fun: float, what: str, tol: float = 1e-6, matrices=None) -> None:
    """Bounds, constraints and objective of a solution ``z = [x, u]``; raises SolverError.

    ``matrices`` are the solver's own ``_lp_matrices(model)`` when the caller has them.
    """
    obj, a_ub, b_ub = _lp_matrices(model) if matrices is None else matrices
    if not np.all(np.isfinite(z)):
        raise SolverError(f"{what} of {model.name}: non-finite solution")
    if z.min() < -tol or z.max() > 1 + tol:
        raise SolverError(f"{what} of {model.name}: solution outside [0, 1] (min {z.min():.3g}, max {z.max():.3g})")
    slack = a_ub @ z - b_ub
    if slack.max(initial=-np.inf) > tol * max(1.0, model.budget):
        raise SolverError(f"{what} of {model.name}: a constraint is violated by {slack.max():.3g}")
    if abs(obj @ z - fun) > tol:
        raise SolverError(f"{what} of {model.name}: reported objective {fun} != recomputed {obj @ z}")


def solve_relaxation(model: MaxCoverageModel, method: str = "highs-ipm", crossover: bool = True) -> RelaxationResult:
    """LP relaxation of eq. (13) (``x, u`` in [0, 1]) with HiGHS; verified before returning.

    ``crossover=False`` (``highs-ipm`` only) stops at the interior-point optimum instead of
    crossing over to an optimal vertex: the same objective (within the IPM tolerance, checked by
    the verification), a different optimal ``x*`` where the optimum is not unique.
    """
    t0 = time.perf_counter()
    obj, a_ub, b_ub = _lp_matrices(model)
    options = {}
    if not crossover:
        if method != "highs-ipm":
            raise SolverError(f"LP relaxation of {model.name}: crossover=False needs method='highs-ipm', not {method!r}")
        options["run_crossover"] = "off"  # a HiGHS option, passed through by linprog
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Unrecognized options detected", category=OptimizeWarning)
        res = linprog(obj, A_ub=a_ub, b_ub=b_ub, bounds=(0.0, 1.0), method=method, options=options)
    if res.status != 0:
        raise SolverError(f"LP relaxation of {model.name} failed: {res.message}")
    z = np.clip(res.x, 0.0, 1.0)
    _verify(model, z, float(res.fun), "LP relaxation", matrices=(obj, a_ub, b_ub))  # HiGHS's objective vs z's
    m = model.n_candidates
    return RelaxationResult(x=z[:m], u=z[m:], objective=float(-(obj @ z)), runtime_s=time.perf_counter() - t0)


def solve_milp(model: MaxCoverageModel, time_limit_s: float = 60.0, mip_rel_gap: float = 1e-4) -> MILPResult:
    """Exact eq. (13) with HiGHS branch and bound (``x`` integral; ``u`` is then integral at the optimum)."""
    t0 = time.perf_counter()
    obj, a_ub, b_ub = _lp_matrices(model)
    m = model.n_candidates
    integrality = np.concatenate([np.ones(m), np.zeros(model.n_points)])
    res = milp(
        obj,
        integrality=integrality,
        bounds=Bounds(0.0, 1.0),
        constraints=[LinearConstraint(a_ub, -np.inf, b_ub)],
        options={"time_limit": float(time_limit_s), "mip_rel_gap": float(mip_rel_gap)},
    )
    if res.x is None:
        raise SolverError(f"MILP of {model.name} found no feasible solution: {res.message}")
    x = np.round(res.x[:m])
    if np.abs(res.x[:m] - x).max() > 1e-6:
        raise SolverError(f"MILP of {model.name}: x is not integral")
    selected = np.flatnonzero(x > 0.5)
    objective = model.coverage_of(selected)
    if objective + 1e-9 < -float(res.fun):
        raise SolverError(f"MILP of {model.name}: reported coverage {-res.fun} exceeds the selection's {objective}")
    if model.cost[selected].sum() > model.budget + 1e-9:
        raise SolverError(f"MILP of {model.name}: selection exceeds the budget")
    dual = -float(res.mip_dual_bound) if res.mip_dual_bound is not None else math.nan
    gap = float(res.mip_gap) if res.mip_gap is not None else math.nan
    return MILPResult(selected=selected, objective=objective, dual_bound=dual, gap=gap,
                      optimal=res.status == 0, runtime_s=time.perf_counter() - t0)


# ----------------------------------------------------------------------------------------------
# 4. Algorithm 1: greedy by marginal gain per unit cost, ties by x*, lazy evaluation
# ----------------------------------------------------------------------------------------------


def tie_keys(cands: Candidates, scores: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
    """Rank of each candidate under Algorithm 1's tie-break: higher ``x*`` first, then a second key.

    The second key is ours (the paper breaks ties by ``x*`` and says no more), ``method.tie_break``:
    with ``rng=None`` (``coordinates``) the lower x, y, orientation; with a generator (``random``) a
    random order of the configurations, drawn along their coordinate order, so that neither key
    depends on the order of the candidate arrays. ``x*`` is rounded to 1e-9 so that solver noise
    does not decide a tie. Returns int64 ranks (M,), a permutation of ``0 .. M-1``.
    """
    coordinate_order = np.lexsort((cands.orientation_deg, cands.y_m, cands.x_m))
    second = np.empty(cands.size, dtype=np.int64)
    second[coordinate_order] = np.arange(cands.size) if rng is None else rng.permutation(cands.size)
    order = np.lexsort((second, -np.round(scores, 9)))
    rank = np.empty(cands.size, dtype=np.int64)
    rank[order] = np.arange(cands.size)
    return rank


def greedy_select(model: MaxCoverageModel, tie_rank: np.ndarray, lazy: bool = True) -> np.ndarray:
    """Algorithm 1: selected candidate indices, in selection order.

    Each round picks, among the unselected candidates that fit the remaining budget (and whose
    group is still free), the one with the largest ``(newly covered points) / c_m``, ties to the
    lowest ``tie_rank``. Stops when no candidate fits.
    """
    a = model.a
    indptr, rows = a.indptr, a.indices
    cost = model.cost.astype(np.float64)
    covered = np.zeros(model.n_points, dtype=bool)
    used_groups: set[int] = set()
    budget_left = float(model.budget)
    selected: list[int] = []

    def gain(m: int) -> int:
        col = rows[indptr[m] : indptr[m + 1]]
        return int(col.size - np.count_nonzero(covered[col]))

    def feasible(m: int) -> bool:
        if cost[m] > budget_left + 1e-12:
            return False
        return model.groups is None or int(model.groups[m]) not in used_groups

    def take(m: int) -> None:
        nonlocal budget_left
        selected.append(m)
        covered[rows[indptr[m] : indptr[m + 1]]] = True
        budget_left -= cost[m]
        if model.groups is not None:
            used_groups.add(int(model.groups[m]))

    if not lazy:
        remaining = set(range(model.n_candidates))
        while True:
            best, best_key = -1, None
            for m in remaining:
                if not feasible(m):
                    continue
                key = (-gain(m) / cost[m], tie_rank[m])
                if best_key is None or key < best_key:
                    best, best_key = m, key
            if best < 0:
                return np.asarray(selected, dtype=np.int64)
            take(best)
            remaining.discard(best)

    # CELF: the heap holds (-(stale gain)/cost, tie rank, m); a stale gain is an upper bound.
    heap = [(-(indptr[m + 1] - indptr[m]) / cost[m], int(tie_rank[m]), m) for m in range(model.n_candidates)]
    heapq.heapify(heap)
    while heap:
        _, rank, m = heapq.heappop(heap)
        if not feasible(m):
            # Budget and groups only shrink: an infeasible candidate never becomes feasible again.
            continue
        key = (-gain(m) / cost[m], rank, m)
        if not heap or key <= heap[0]:
            take(m)
        else:
            heapq.heappush(heap, key)
    return np.asarray(selected, dtype=np.int64)


# ----------------------------------------------------------------------------------------------
# 5. Duty cycles: the continuous knapsack of eq. (14)
# ----------------------------------------------------------------------------------------------


def knapsack_duty_cycles(alpha: np.ndarray, f_max: float, k_avg: float) -> np.ndarray:
    """Optimal ``f`` of ``max sum alpha_j f_j`` s.t. ``0 <= f_j <= f_max``, ``sum f_j <= K_avg``.

    Devices in order of decreasing ``alpha`` (ties by index) get ``f_max`` until ``K_avg`` is
    spent; the next gets the remainder (the classic greedy optimum of the continuous knapsack).
    Devices with ``alpha = 0`` get 0 (they cover nothing).

    The number of devices at ``f_max`` is ``floor(K_avg / f_max)`` counted to within ``1e-9``
    relative, and a remainder below ``1e-9 f_max`` is none: so ``K_avg = N f_max`` gives each
    device exactly ``f_max``, not a last one a rounding error below it, and ``K_avg = 3 f_max``
    gives no fourth device a duty cycle of 1e-17 (active, yet never asking within any horizon).
    """
    alpha = np.asarray(alpha, dtype=np.float64)
    f = np.zeros(alpha.shape[0])
    order = np.argsort(-alpha, kind="stable")
    order = order[alpha[order] > 0]
    if f_max <= 0 or k_avg <= 0:
        return f
    ratio = float(k_avg) / f_max
    full = min(order.size, int(math.floor(ratio + 1e-9 * max(1.0, ratio))))
    f[order[:full]] = f_max
    rest = float(k_avg) - full * f_max
    if full < order.size and rest > 1e-9 * f_max:
        f[order[full]] = min(f_max, rest)
    return f


# ----------------------------------------------------------------------------------------------
# The method
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LPResult:
    """Output of :func:`optimize_lp`: deployment, total runtime and where the time went."""

    deployment: Deployment
    runtime_s: float
    runtime_breakdown_s: dict[str, float] = field(default_factory=dict)
    relaxation_objective: float = math.nan
    greedy_objective: float = math.nan
    milp: MILPResult | None = None

    def report(self) -> dict:
        """Scalars for the deployment file's ``reported`` block (binary coverage on the optimisation grid)."""
        out = {"relaxation_objective": self.relaxation_objective, "selection_objective": self.greedy_objective}
        if self.milp is not None:
            out.update(milp_gap=self.milp.gap, milp_dual_bound=self.milp.dual_bound, milp_optimal=self.milp.optimal)
        return out


#: Most candidate positions of the lattice (a 1,000 x 1,000 lattice).
MAX_POSITIONS = 10**6


def relaxation_size(scenario: ScenarioConfig, spacing_m: float, step_deg: float,
                    resolution_m: float) -> tuple[int, int, int, float]:
    """``(positions, candidates M, points P, expected non-zeros)`` of ``a_{i,m}`` and so of the LP
    relaxation of eq. (13), without building it: the non-zeros are M times the optimisation-grid
    points in a sector (at most P). Raises ConfigError where the lattice or the grid does not
    divide the region."""
    n_side = check_candidate_spacing(scenario.region_m, spacing_m)
    m = n_side**2 * orientation_set(scenario.fov_deg, float(step_deg)).size
    cells = whole_cells(scenario.region_m, resolution_m, "method.optimisation_resolution_m")
    per_sector = scenario.sensor.sector_area_m2 / resolution_m / resolution_m  # inf for an absurdly fine grid
    return n_side**2, m, cells**2, float(m) * min(float(cells) * float(cells), per_sector)


#: Peak memory of the LP method per expected non-zero of its coverage matrix (:func:`relaxation_size`):
#: the matrix, its copies into HiGHS and the interior point's factors. Measured 223-227 bytes
#: (peak RSS over the process's before, 20-120 m regions, 0.36-3.3 million non-zeros); 32 had let a
#: 1000 m region start and be killed by the kernel's out-of-memory killer at 23 GiB.
LP_BYTES_PER_NONZERO = 256.0


def check_model_size(scenario: ScenarioConfig, spacing_m: float, step_deg: float, resolution_m: float,
                     bytes_per_nonzero: float = LP_BYTES_PER_NONZERO) -> None:
    """Refuse, naming the setting, a candidate lattice or coverage matrix that would not fit:
    at most ``MAX_POSITIONS`` positions, and the matrix's expected non-zeros
    (:func:`relaxation_size`, ``bytes_per_nonzero`` each at the method's peak) within half the memory."""
    positions, m, _, nonzeros = relaxation_size(scenario, spacing_m, step_deg, resolution_m)
    if positions > MAX_POSITIONS:
        raise ConfigError(f"method.candidate_spacing_m={spacing_m} gives {positions:.3g} candidate "
                          f"positions; at most {MAX_POSITIONS:.0e}")
    check_memory(bytes_per_nonzero * nonzeros,
                 f"the coverage matrix of {m:,} candidates at method.optimisation_resolution_m={resolution_m} has "
                 f"about {nonzeros:.3g} non-zeros", "use a coarser method.optimisation_resolution_m or fewer "
                 "candidates (a coarser method.candidate_spacing_m or a larger method.orientation_step_deg)")


def build_model(scenario: ScenarioConfig, method: LPMethodConfig) -> tuple[Candidates, MaxCoverageModel]:
    """Candidates and eq. (13) for a scenario: cost ``c_m = cost_per_device``, budget ``N c`` unless set."""
    sensor = scenario.sensor
    budget = float(scenario.devices * method.cost_per_device if method.budget is None else method.budget)
    if budget < method.cost_per_device:
        raise ConfigError(f"method.budget={method.budget} is below method.cost_per_device={method.cost_per_device}: "
                          f"no device fits")
    if budget > scenario.devices * method.cost_per_device * (1 + 1e-9):
        raise ConfigError(f"method.budget={method.budget} pays for {budget / method.cost_per_device:g} devices at "
                          f"method.cost_per_device={method.cost_per_device}, more than the scenario's N="
                          f"{scenario.devices}: the LP method places at most N devices; use a budget of at most "
                          f"N * cost_per_device = {scenario.devices * method.cost_per_device:g}, or a larger N")
    spacing, step, spacing_key = candidate_setting(scenario, method)
    check_model_size(scenario, spacing, step, method.optimisation_resolution_m)
    cands = make_candidates(scenario.region_m, spacing, scenario.fov_deg, step)
    wanted = min(scenario.devices, int(math.floor(budget / method.cost_per_device + 1e-9)))
    n_positions = int(cands.position_id.max()) + 1
    if method.one_per_position and n_positions < wanted:  # at most one configuration per position
        raise ConfigError(
            f"method.one_per_position: {spacing_key}={spacing!r} gives {n_positions} "
            f"positions for N={scenario.devices} devices, so the LP method would place only {n_positions}; use a "
            f"finer lattice or one_per_position=false")
    if cands.size < wanted:  # each configuration is selected at most once (x_m binary)
        raise ConfigError(
            f"{spacing_key}={spacing!r} gives {n_positions} positions x "
            f"{cands.size // n_positions} orientations = {cands.size} candidate configurations for "
            f"N={scenario.devices} devices: the LP method selects each at most once, so it would place only "
            f"{cands.size}; use a finer lattice" + ("" if scenario.fov_deg >= 360 else
                                                     " or a smaller method.orientation_step_deg"))
    grid = EvaluationGrid(scenario.region_m, method.optimisation_resolution_m)
    a = coverage_matrix(cands, sensor, grid)
    model = MaxCoverageModel(
        a=a,
        cost=np.full(cands.size, float(method.cost_per_device)),
        budget=budget,
        groups=cands.position_id if method.one_per_position else None,
        name=f"eq.13[FoV={scenario.fov_deg:g}, N={scenario.devices}, M={cands.size}, P={grid.n_points}]",
    )
    return cands, model


def optimize_lp(scenario: ScenarioConfig, method: LPMethodConfig, rng: np.random.Generator) -> LPResult:
    """The LP method end to end: matrix, relaxation, Algorithm 1 (or the exact MILP), duty cycles.

    ``rng`` draws Algorithm 1's second tie-break key where ``method.tie_break`` is ``random`` (the
    default); with ``coordinates`` it is unused and the method is deterministic.
    """
    ties = None  # the generator of Algorithm 1's second key (the exact MILP has no ties to break)
    if method.tie_break == "random" and not method.exact_milp:
        if rng is None:
            raise ConfigError("method.tie_break=random draws from the method's generator; pass one (or use coordinates)")
        ties = rng
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    cands, model = build_model(scenario, method)
    times["matrix_s"] = time.perf_counter() - t0
    relax = solve_relaxation(model, method=method.lp_solver, crossover=method.lp_crossover)
    times["lp_s"] = relax.runtime_s
    t1 = time.perf_counter()
    milp_result = None
    if method.exact_milp:
        milp_result = solve_milp(model, time_limit_s=method.milp_time_limit_s)
        selected = milp_result.selected
        times["milp_s"] = milp_result.runtime_s
    else:
        selected = greedy_select(model, tie_keys(cands, relax.x, ties), lazy=True)
        times["greedy_s"] = time.perf_counter() - t1
    objective = model.coverage_of(selected)
    if objective > relax.objective + 1e-6:
        raise SolverError(
            f"{model.name}: the LP relaxation ({relax.objective:.6f}) is below a feasible selection "
            f"({objective:.6f}); the LP solution is wrong"
        )
    t2 = time.perf_counter()
    alpha = np.diff(model.a.indptr)[selected].astype(np.float64)
    k_avg = method.k_avg_fraction * scenario.devices * scenario.f_max
    duty = knapsack_duty_cycles(alpha, scenario.f_max, k_avg)
    times["duty_cycles_s"] = time.perf_counter() - t2
    runtime = time.perf_counter() - t0
    dep = Deployment(
        region_m=scenario.region_m,
        sensor=scenario.sensor,
        window_tti=scenario.window_tti,
        x_m=cands.x_m[selected].astype(np.float64),
        y_m=cands.y_m[selected].astype(np.float64),
        orientation_deg=cands.orientation_deg[selected].astype(np.float64),
        duty_cycle=duty,
        energy=scenario.energy,
        horizon_tti=scenario.horizon_tti,
        t_on_tti=method.t_on_tti,
        method="lp",
    )
    return LPResult(deployment=dep, runtime_s=runtime, runtime_breakdown_s=times,
                    relaxation_objective=relax.objective, greedy_objective=objective, milp=milp_result)
