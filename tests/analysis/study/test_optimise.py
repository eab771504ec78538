"""The NES design search: Pareto utilities, NSGA-II on problems with known fronts, determinism,
resumption from the run cache, the bore-room constraint, and a small real smoke run."""
import math
import numpy as np
import pytest

from pistones.analysis.study.design_space import design_space, pendulum_room
from pistones.analysis.study.evaluation import objectives
from pistones.analysis.study.optimise import run_optimise
from pistones.analysis.study.pareto import dominates, nsga2_search, pareto_mask
from pistones.analysis.study.writers import pareto_csv
from pistones.analysis.study.cache import METRICS, Task
from pistones.models import ParameterError, default_params

from helpers import _cycles, analytic_runner  # noqa: F401  (importable by dask workers: tests/ is on their path)


# --------------------------------------------------------------------------- Pareto utilities

def test_pareto_mask_matches_pymoo_non_dominated_sorting():
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    rng = np.random.default_rng(7)
    for m in (2, 3, 4):
        F = np.round(rng.random((150, m)), 2)        # rounding creates ties and duplicates
        ours = np.nonzero(pareto_mask(F))[0]
        theirs = np.sort(NonDominatedSorting().do(F, only_non_dominated_front=True))
        assert np.array_equal(ours, theirs)
    F = np.array([[0.0, 1.0], [1.0, 0.0], [0.5, 0.5], [0.6, 0.6], [np.nan, -5.0], [0.5, 0.5]])
    assert pareto_mask(F).tolist() == [True, True, True, False, False, True]
    assert dominates([0, 0], [0, 1]) and not dominates([0, 1], [0, 1]) and not dominates([0, 2], [1, 1])


# --------------------------------------------------------------------------- the generic search

def zdt1(X, gen):
    """ZDT1 (Zitzler, Deb, Thiele 2000): front f2 = 1 - sqrt(f1), f1 in [0, 1], at x_2.. = 0."""
    f1 = X[:, 0]
    g = 1.0 + 9.0 * X[:, 1:].mean(axis=1)
    return np.c_[f1, g * (1.0 - np.sqrt(f1 / g))], {}


def test_nsga2_recovers_the_zdt1_front():
    res = nsga2_search(zdt1, [0, 0], [1, 1], n_obj=2, budget=1200, pop_size=40, seed=4)
    F = res.F[res.front]
    assert len(res.F) == 1200 and res.feasible.all()
    # distance of every front point from the exact front (f2 above it by g - 1 >= 0)
    gap = F[:, 1] - (1.0 - np.sqrt(F[:, 0]))
    assert gap.min() >= -1e-12 and gap.max() < 0.01
    # and the front is covered: no hole wider than 0.05 in f1, ends reached
    f1 = np.sort(F[:, 0])
    assert f1[0] < 0.01 and f1[-1] > 0.99 and np.diff(f1).max() < 0.05
    assert [g.evaluations for g in res.progress][-1] == 1200
    assert res.progress[-1].front_size == len(np.unique(F, axis=0))


def test_same_seed_same_proposals_bit_for_bit():
    a = nsga2_search(zdt1, [0, 0, 0], [1, 1, 1], n_obj=2, budget=130, pop_size=20, seed=11)
    b = nsga2_search(zdt1, [0, 0, 0], [1, 1, 1], n_obj=2, budget=130, pop_size=20, seed=11)
    c = nsga2_search(zdt1, [0, 0, 0], [1, 1, 1], n_obj=2, budget=130, pop_size=20, seed=12)
    assert a.X.tobytes() == b.X.tobytes() and a.F.tobytes() == b.F.tobytes()
    assert np.array_equal(a.front, b.front)
    assert not np.array_equal(a.X, c.X)
    assert len(a.X) == 130                       # the last generation is cut to the budget


def test_failed_points_are_infeasible_not_fatal():
    def ev(X, gen):
        F, _ = zdt1(X, gen)
        F[X[:, 0] > 0.5] = np.nan                # half the box "fails"
        return F, {}

    res = nsga2_search(ev, [0, 0], [1, 1], n_obj=2, budget=200, pop_size=20, seed=1)
    assert (~res.feasible).any()
    assert res.front.any() and res.feasible[res.front].all()
    assert (res.X[res.front, 0] <= 0.5).all()


# --------------------------------------------------------------------------- through the run cache

def _params(cycles=4, stat=3):
    return default_params().with_values({"run.cycles": cycles, "run.stat_cycles": stat})


def test_search_recovers_a_known_front_through_the_cache(tmp_path):
    p = _params()
    space = design_space(p)
    res = run_optimise(p, space, tmp_path, budget=400, pop_size=20, seed=4, runner=analytic_runner)
    assert len(res.evaluations) == 400 and res.n_simulations == len(list((tmp_path / "runs").glob("*.json"))) - 1
    front = res.front_evaluations()
    sev = np.array([e.objectives["severity"][0] for e in front])
    pl = np.array([e.objectives["power_loss"][0] for e in front])
    # exact objectives of the stand-in at the evaluated design
    for e in front[:5]:
        u, v, w = (e.values["epsilon"] - 5) / 15, (e.values["k_t"] - 10) / 100, e.values["c_t"] / 0.04
        assert e.objectives["severity"][0] == pytest.approx(100 * (0.5 * u - v * v), abs=1e-9)
        assert e.objectives["power_loss"][0] == pytest.approx(50 * u * u + 100 * w, abs=1e-9)
        assert e.objectives["noi"][0] == 0.0
    # the front's designs with severity >= 0 lie on or above increase = severity^2/50 (exactly:
    # sev <= 50 u, increase >= 50 u^2), most of them close to it ...
    m = sev >= 0
    gap = pl[m] - sev[m] ** 2 / 50.0
    assert gap.min() > -1e-9 and np.median(gap) < 0.5
    # ... and the exact front (severity 0..50 %) is covered: distance from each of its points
    # to the nearest found design, both objectives scaled by 50 % (inverted generational distance)
    st = np.linspace(0.0, 50.0, 51)
    d = np.hypot((sev[m][None, :] - st[:, None]) / 50, (pl[m][None, :] - st[:, None] ** 2 / 50) / 50).min(axis=1)
    assert d.max() < 0.08 and d.mean() < 0.02
    # sorted by power-loss increase, each design once
    assert np.all(np.diff(pl) >= 0) and len({e.key for e in front}) == len(front)


def test_fixed_seed_same_front_serial_and_pool(tmp_path):
    p = _params()
    space = design_space(p, length=(0.03, 0.045))
    a = run_optimise(p, space, tmp_path / "a", budget=60, pop_size=12, seed=5, runner=analytic_runner, workers=1)
    b = run_optimise(p, space, tmp_path / "b", budget=60, pop_size=12, seed=5, runner=analytic_runner, workers=2)
    assert pareto_csv(a) == pareto_csv(b) and len(a.front) > 0
    lengths = {e.values["length"] for e in a.evaluations}
    assert len(lengths) > 10 and min(lengths) >= 0.03 and max(lengths) <= 0.045


class Interrupt:
    """Stand-in that is killed (KeyboardInterrupt) after ``limit`` runs; counts calls."""

    def __init__(self, limit=None):
        self.limit, self.calls = limit, 0

    def __call__(self, task):
        if self.limit is not None and self.calls >= self.limit:
            raise KeyboardInterrupt
        self.calls += 1
        return analytic_runner(task)


def test_interrupted_search_resumes_from_its_cache(tmp_path):
    p = _params()
    space = design_space(p)
    kw = dict(budget=80, pop_size=16, seed=9, workers=1)
    ref = run_optimise(p, space, tmp_path / "ref", runner=analytic_runner, **kw)
    killed = Interrupt(limit=37)
    with pytest.raises(KeyboardInterrupt):
        run_optimise(p, space, tmp_path / "run", runner=killed, **kw)
    assert len(list((tmp_path / "run" / "runs").glob("*.json"))) == 37
    again = Interrupt()
    res = run_optimise(p, space, tmp_path / "run", runner=again, **kw)
    # the replay re-proposes the same designs: the 37 stored runs are not repeated
    assert again.calls == ref.n_simulations + 1 - 37
    assert res.n_cached == 37 and pareto_csv(res) == pareto_csv(ref)
    # a third run computes nothing
    idle = Interrupt(limit=0)
    assert pareto_csv(run_optimise(p, space, tmp_path / "run", runner=idle, **kw)) == pareto_csv(ref)


def test_objectives_against_a_hand_computation():
    base = {"status": "ok", "cycles": [1, 2], "metrics": {m: [2.0, 4.0] for m in METRICS}}
    base["metrics"]["power_loss_mean"] = [100.0, 110.0]
    rec = {"status": "ok", "cycles": [1, 2], "metrics": {m: [1.0, 2.0] for m in METRICS}}
    rec["metrics"]["et_acc_max"] = [-6.0, -3.0]         # |.|: mean 4.5 against 3
    rec["metrics"]["power_loss_mean"] = [115.5, 115.5]
    obj, pl = objectives(base, rec)
    assert obj["severity"][0] == pytest.approx(100 * (1 - (1.5 + 0.5 + 0.5 + 0.5) / 4))
    assert obj["noi"][0] == pytest.approx(50.0) and obj["et"][0] == pytest.approx(50.0)
    assert obj["power_loss"][0] == pytest.approx(100 * (115.5 / 105 - 1)) and pl == 115.5
    lo, hi = obj["power_loss"][1:]
    assert lo < 10.0 < hi
    obj, pl = objectives(base, {"status": "failed", "metrics": {}})
    assert all(math.isnan(v[0]) for v in obj.values()) and math.isnan(pl)


# --------------------------------------------------------------------------- the design space

def test_pendulum_room_and_ranges():
    p = default_params()
    room = pendulum_room(p)
    assert room == pytest.approx(0.096 / 2 - 20e-6, rel=1e-15)
    assert pendulum_room(p, 30.0) == pytest.approx(2 * room, rel=1e-12)
    with pytest.raises(ParameterError, match="does not fit the bore"):
        design_space(p, length=(0.03, 0.05))            # the paper's 50 mm needs a swing limit
    design_space(p, length=(0.03, 0.05), max_swing_deg=70.0)
    with pytest.raises(ParameterError):
        design_space(p, mass_ratio=(12.5, 12.5), k_t=(80, 80), c_t=(0.02, 0.02))
    sp = design_space(p, mass_ratio=(12.5, 12.5))
    assert [v.name for v in sp.free] == ["k_t", "c_t"]
    assert sp.values([50.0, 0.01]) == {"nes.mass_ratio": 12.5, "nes.k_t": 50.0, "nes.c_t": 0.01}
    assert sp.round(np.array([[50.00049, 0.0123456789]])).tolist() == [[50.0, 0.012346]]


# --------------------------------------------------------------------------- the command

def _cli(capsys, *args):
    """Run ``pistones ARGS`` in this process; returns (exit status, stdout, stderr)."""
    from pistones.analysis.cli.main import main

    capsys.readouterr()
    rc = main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("bad", [["--kt-range", "110:10"], ["--budget", "3"], ["--lt-range", "0.03:0.06"],
                                 ["--ct-range", "a:b"], ["--eval-cycles", "9", "--cycles", "4"]])
def test_cli_bad_input_exit_2_nothing_written(tmp_path, capsys, bad):
    out = tmp_path / "o"
    rc, _, err = _cli(capsys, "optimise", "--out", str(out), *bad)
    assert rc == 2, err
    assert err.startswith("pistones: error:") and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_real_smoke_run(tmp_path, capsys):
    """Two cycles per run, 4 designs + the paper's 6, through the real integrator and the CLI."""
    out = tmp_path / "o"
    rc, _, err = _cli(capsys, "optimise", "--budget", "4", "--pop-size", "4", "--cycles", "2", "--eval-cycles", "2",
                      "--workers", "1", "--out", str(out))
    assert rc == 0, err
    assert "front" in err and "generation 1" in err
    lines = (out / "pareto.csv").read_text().splitlines()
    assert lines[0].startswith("epsilon,k_t,c_t,length,severity,") and 1 <= len(lines) - 1 <= 4
    import json

    doc = json.loads((out / "optimise.json").read_text())
    assert doc["n_evaluations"] == 4 and len(doc["references"]) == 6
    assert all(math.isfinite(f["objectives"]["power_loss"][0]) for f in doc["front"])
    assert {p.name for p in (out / "figures").iterdir()} == {"pareto_severity.png", "pareto_noi.png",
                                                             "pareto_et.png", "progress.png"}
    # rerun: everything from the cache, same front
    rc, _, err = _cli(capsys, "optimise", "--budget", "4", "--pop-size", "4", "--cycles", "2", "--eval-cycles", "2",
                      "--workers", "1", "--no-plots", "--out", str(out))
    assert rc == 0 and "0 computed" in err
    assert (out / "pareto.csv").read_text().splitlines() == lines


@pytest.mark.slow
def test_dask_scheduler_gives_the_same_front(tmp_path):
    """The search's runs go through the sweep's dask.distributed path unchanged."""
    distributed = pytest.importorskip("distributed")
    p = _params()
    space = design_space(p, mass_ratio=(12.5, 12.5))
    kw = dict(budget=24, pop_size=8, seed=2, runner=analytic_runner)
    local = run_optimise(p, space, tmp_path / "local", workers=1, **kw)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        res = run_optimise(p, space, tmp_path / "dask", scheduler=cluster.scheduler_address, **kw)
    assert res.n_computed == local.n_computed == 25 and pareto_csv(res) == pareto_csv(local)
