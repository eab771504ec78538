"""The oil balance of Exudyn's rigid mass-conserving film, against the direct ODE's, as docs/exudyn.md quotes it.

Usage: python scripts/exudyn_fill_balance.py [--cycles N] [--asperity] [--write]

Exudyn's ``SkirtFilm`` with ``lube.cavitation = mass-conserving`` carries the fill fractions as ODE1
coordinates, updated by Heun's explicit rule within its implicit step (docs/exudyn.md, "Mass-conserving film
and liner-film supply"). Its oil balance is therefore a real check of the time integration, not an identity:
``FillStates`` adds up the kernel's edge inflow and end fluxes by the same rule and records the film's fill and
the liner at every cycle boundary; ``analysis.backends.exudyn.film.fill_supply_metrics`` applies the direct
ODE's formulas. Printed as a Markdown table, per cycle, 2-DOF, default design, flooded and with the default
2-um liner film: ``oil_balance_rel_residual`` (the film's oil against its inflow), with the liner film
``mass_balance_rel_residual`` (film + liner - side leakage), ``liner_oil_volume`` and ``oil_side_leakage``, at
GA steps 0.1 (the default) and 0.05 deg, beside the direct ODE's production run (``simulate --backend ode``).

``--asperity`` prints instead the ``asperity_share`` of the side load per cycle (issue 21 item 7) of both
mass-conserving films on Exudyn, the rigid film (``FillStates``) and the dynamic elastic skirt (``ContentStates``),
each flooded and with the liner film, at GA 0.1 and 0.05 deg beside the direct ODE's (at the default tolerance,
the reference of the last column, and at rtol 1e-9 and 1e-10: how far its own value moves): the rigid film with a
rougher pair (``friction.sigma`` = ``ROUGH``, so that both sides carry asperity load), the elastic one at the
default roughness (its deformed film comes within 0.4 um of the liner).

``--cycles N`` (default 2, at least 1). ``--write`` replaces the block ``exudyn_fill_balance`` (with
``--asperity``: ``exudyn_asperity_share``) of docs/exudyn.md (scripts/docblock.py). A few minutes of CPU.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from docblock import parse_one_line, print_and_write, run_check  # noqa: E402

BLOCK = "exudyn_fill_balance"
ASPERITY_BLOCK = "exudyn_asperity_share"
#: the rigid film's roughness for ``--asperity`` (m): 4 sigma = 12 um, above both sides' smallest film (5.6 and 9.4 um)
ROUGH = 3.0e-6
#: the dynamic elastic skirt of ``--asperity`` (tests/analysis/backends/test_exudyn_content.py's)
ELASTIC = {"lube.skirt": "elastic", "lube.elasticity": "dynamic", "lube.richardson": 0}
#: ``--asperity``: the direct ODE also at these tighter tolerances, for its own change with the step sequence
ODE_RTOLS = (1e-9, 1e-10)
KEYS = ("oil_balance_rel_residual", "mass_balance_rel_residual", "liner_oil_volume", "oil_side_leakage")


def _params(supply, cycles):
    from pistones.models import default_params

    return default_params().with_values({"contact.model": "reynolds", "lube.cavitation": "mass-conserving",
                                         "lube.supply": supply, "run.cycles": cycles}, source="exudyn_fill_balance")


def _row(supply, label, result, keys):
    """One table row: the run's per-cycle values of ``keys`` (blank for the other columns), its smallest fill."""
    m = result.cycle_metrics
    cells = [" / ".join(f"{float(v):.3g}" for v in m[k].values) if k in keys and k in m else "" for k in KEYS]
    return (f"| {supply} | {label} | " + " | ".join(cells) +
            f" | {float(m['min_fill_fraction'].min()):.3f} | {result.solve_s:.1f} |")


def table(cycles, log):
    from pistones.analysis.backends.exudyn.run import run_exudyn
    from pistones.analysis.backends.simulate import simulate

    out = ["| supply | run | " + " | ".join(f"{k} (cycle 1 / 2 ...)" for k in KEYS) + " | min fill | solve (s) |",
           "|---" * (len(KEYS) + 4) + "|"]
    for supply in ("flooded", "liner-film"):
        p = _params(supply, cycles)
        keys = KEYS if supply == "liner-film" else KEYS[:1]
        runs = [(f"Exudyn GA {step:g} deg", lambda step=step: run_exudyn(p, nes=False, cycles=cycles, store="all",
                                                                          step=step)) for step in (0.1, 0.05)]
        runs.append(("direct ODE", lambda: simulate(p, backend="ode", nes=False)))
        for label, run in runs:
            r = run()
            if not r.success:
                raise RuntimeError(f"{label} run failed ({supply}): {r.message}")
            out.append(_row(supply, label, r, keys))
            log(out[-1])
    return out


def asperity_table(cycles, log):
    """The ``--asperity`` table: per film and supply, Exudyn's ``asperity_share`` per cycle at two steps and the
    direct ODE's, with the relative difference of Exudyn's to the ODE's in the last cycle."""
    from pistones.analysis.backends.exudyn.run import run_exudyn
    from pistones.analysis.backends.simulate import simulate

    out = ["| film | supply | run | asperity_share (cycle 1 / 2 ...) | against the default ODE (last cycle) | "
           "solve (s) |",
           "|---" * 6 + "|"]
    for film, extra in (("rigid, friction.sigma 3 um", {"friction.sigma": ROUGH}), ("dynamic elastic", ELASTIC)):
        for supply in ("flooded", "liner-film"):
            p = _params(supply, cycles).with_values(extra, source="exudyn_fill_balance")
            o = simulate(p, backend="ode", nes=False)
            if not o.success:
                raise RuntimeError(f"direct ODE run failed ({film}, {supply}): {o.message}")
            ref = float(o.cycle_metrics["asperity_share"].values[-1])
            runs = [*((f"Exudyn GA {step:g} deg",
                       lambda step=step, p=p: run_exudyn(p, nes=False, cycles=cycles, store="all", step=step))
                      for step in (0.1, 0.05)), ("direct ODE", lambda o=o: o)]
            # the ODE's own change with its tolerance (atol = rtol x 1e-4 m, the default's ratio)
            runs += [(f"direct ODE, rtol {rt:g}", lambda rt=rt, p=p: simulate(
                p.with_values({"solver.rtol": rt, "solver.atol": rt * 1e-4}, source="exudyn_fill_balance"),
                backend="ode", nes=False)) for rt in ODE_RTOLS]
            for label, run in runs:
                r = run()
                if not r.success:
                    raise RuntimeError(f"{label} run failed ({film}, {supply}): {r.message}")
                v = r.cycle_metrics["asperity_share"].values
                rel = f"{abs(float(v[-1]) - ref) / ref:.1e}" if label != "direct ODE" and ref > 0 else ""
                out.append(f"| {film} | {supply} | {label} | " + " / ".join(f"{float(x):.6g}" for x in v)
                           + f" | {rel} | {r.solve_s:.1f} |")
                log(out[-1])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=2, help="engine cycles per run (>= 1)")
    ap.add_argument("--asperity", action="store_true", help="the asperity share of both mass-conserving films instead")
    ap.add_argument("--write", action="store_true", help=f"write the table into block {BLOCK} (with --asperity "
                    f"{ASPERITY_BLOCK}) of docs/exudyn.md")
    a, code = parse_one_line(ap, argv, "exudyn_fill_balance")
    if a is None:
        return code
    if a.cycles < 1:
        print(f"exudyn_fill_balance: --cycles must be >= 1, got {a.cycles}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    lines, code = run_check("exudyn_fill_balance",
                            lambda log: (asperity_table if a.asperity else table)(a.cycles, log))
    if lines is None:
        return code
    lines += ["", f"({a.cycles} cycles per run; {time.perf_counter() - t0:.0f} s for the whole check.)"]
    command = "python scripts/exudyn_fill_balance.py" + (" --asperity" if a.asperity else "") + \
        (f" --cycles {a.cycles}" if a.cycles != 2 else "") + " --write"
    print_and_write(lines, a.write, "docs/exudyn.md", ASPERITY_BLOCK if a.asperity else BLOCK,
                    "exudyn_fill_balance.py", command)
    return 0


if __name__ == "__main__":
    sys.exit(main())
