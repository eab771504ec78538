"""Bad input over all ten commands: exit status 2, one line naming the value or file, nothing written.

Table-driven (issue 15). Every case runs the CLI in-process; almost all fail before any
computation. Placeholders ``{name}`` in a case are the fixture files of :func:`files`.
For each case the test asserts:

- the exit status is 2 (argparse's own errors raise ``SystemExit(2)``);
- stderr is one line, holds the expected fragment (the value or the file), no traceback;
- ``--out`` was not created (for the existing-file cases: the file is unchanged).
"""
from __future__ import annotations

import itertools
import os
from pathlib import Path

import numpy as np
import pytest

from pistones.analysis.cli import main
from pistones.models.params import ParameterError

# --------------------------------------------------------------------------- fixture files

MODEL_SYNTAX = "def build(mbs, params, table:\n    pass\n"
MODEL_RAISES = "raise RuntimeError('broken on import')\n"
MODEL_EXIT = "import sys\nsys.exit(3)\n"
MODEL_NOBUILD = "x = 1\n"
MODEL_BUILD_RAISES = "def build(mbs, params, table, **kw):\n    raise ValueError('bad build')\n"
MODEL_BUILD_EXIT = "def build(mbs, params, table, **kw):\n    raise SystemExit(3)\n"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    f = {}

    def put(name, content):
        p = d / name
        if isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(content)
        f[name.replace(".", "_")] = str(p)

    put("binary.bin", bytes(range(256)) * 4)
    put("bad.toml", "[engine\nbore = 1\n")
    put("unit.toml", "[engine]\nbore = { value = 96, unit = \"mm\" }\n")
    put("group.toml", "[bogus]\nx = 1\n")
    put("clearance.toml", "[contact]\nclearance = 1.0\n")
    put("wet.toml", "[contact]\nmodel = \"reynolds\"\n")
    put("p3.csv", "0,1e5,7\n" + "".join(f"{a},1e5,7\n" for a in range(10, 730, 10)))
    put("pnan.csv", "0,1e5\n" + "".join(f"{a},{'nan' if a == 100 else '1e5'}\n" for a in range(10, 730, 10)))
    put("pword.csv", "angle,p\n0,1e5\n10,oops\n20,1e5\n720,1e5\n")
    put("pfew.csv", "0,1e5\n720,1e5\n")
    put("pdec.csv", "0,1e5\n20,1e5\n10,1e5\n720,1e5\n")
    put("pshort.csv", "".join(f"{a},1e5\n" for a in range(0, 400, 10)))
    put("pneg.csv", "".join(f"{a},{-1 if a == 50 else 1e5}\n" for a in range(0, 730, 10)))
    # a trace in absurd units: 360 deg far above the 1000-bar trace bound (TRACE_MAX_PA)
    put("phuge.csv", "".join(f"{a},{1e30 if a == 360 else 1e5}\n" for a in range(0, 730, 10)))
    put("syntax.py", MODEL_SYNTAX)
    put("raises.py", MODEL_RAISES)
    put("sysexit.py", MODEL_EXIT)
    put("nobuild.py", MODEL_NOBUILD)
    put("buildraises.py", MODEL_BUILD_RAISES)
    put("buildexit.py", MODEL_BUILD_EXIT)
    put("sel_garbage.json", "{not json")
    put("sel_schema.json", '{"schema": "other/1"}')
    put("sel_list.json", "[]")
    existing = d / "existing_file"
    existing.write_text("user data\n")
    f["existing"] = str(existing)
    # sweep result folders that select must refuse
    for name, content in (("truncated", None), ("empty", b""), ("garbage", b"not a netcdf file at all" * 10),
                          ("foreign", None), ("nosweep", None)):
        sub = d / f"res_{name}"
        sub.mkdir()
        f[f"res_{name}"] = str(sub)
        if name == "nosweep":
            continue
        if name in ("truncated", "foreign"):
            import xarray as xr

            ds = xr.Dataset({"a": ("x", np.arange(1000.0))}, attrs={"title": "someone else's data"})
            data = bytes(ds.to_netcdf(None, engine="h5netcdf"))
            content = data[: len(data) // 2] if name == "truncated" else data
        (sub / "sweep.nc").write_bytes(content)
    # friction --results folders
    for name, text in (("garbage", "{oops"), ("none", '{"schema": "pistones.selection/1", "mass_ratios": []}'),
                       ("binary", bytes(range(256)))):
        sub = d / f"selres_{name}"
        sub.mkdir()
        if isinstance(text, bytes):
            (sub / "selection.json").write_bytes(text)
        else:
            (sub / "selection.json").write_text(text)
        f[f"selres_{name}"] = str(sub)
    f["missing"] = str(d / "does_not_exist")
    # issue 27: hostile input files -- a FIFO (would block for ever), devices (endless), files
    # above the size caps, a TOML nested too deeply for the parser, a foreign file's first line
    os.mkfifo(d / "fifo")
    f["fifo"] = str(d / "fifo")
    put("huge_params.toml", "[engine]\nbore = \"" + "x" * (2 << 20) + "\"\n")
    put("nested.toml", "engine = " + "[" * 100_000 + "]" * 100_000 + "\n")
    put("longvalue.toml", "[engine]\nbore = \"" + "y" * 500_000 + "\"\n")
    put("ptrace_huge.csv", "0,1e5\n" * 3_000_000)                          # 18 MB: above the 16 MiB cap
    put("passwd.csv", "root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1:daemon:/usr/sbin\n")
    put("model_huge.py", "x = 1\n" + "#" * (2 << 20) + "\n")
    put("model_notmodel.py", "def build(mbs, params, table, **kw):\n    return 42\n")
    (d / "model_dir.py").mkdir()
    f["model_dir_py"] = str(d / "model_dir.py")
    sub = d / "res_fifo"
    sub.mkdir()
    os.mkfifo(sub / "sweep.nc")
    f["res_fifo"] = str(sub)
    sub = d / "res_noobjective"
    sub.mkdir()
    import xarray as xr

    xr.Dataset({"status": (("epsilon", "k_t", "c_t"), np.ones((1, 1, 1)))},
               coords={"epsilon": [10.0], "k_t": [50.0], "c_t": [0.01], "cycle": [1, 2]},
               attrs={"title": "pistones NES design sweep"}).to_netcdf(sub / "sweep.nc", engine="h5netcdf")
    f["res_noobjective"] = str(sub)
    sub = d / "selres_nan"
    sub.mkdir()
    (sub / "selection.json").write_text('{"schema": "pistones.selection/1", "mass_ratios": '
                                        '[{"epsilon": 10, "optimum": {"k_t": NaN, "c_t": 0.01}}]}')
    f["selres_nan"] = str(sub)
    sub = d / "selres_fifo"
    sub.mkdir()
    os.mkfifo(sub / "selection.json")
    f["selres_fifo"] = str(sub)
    import pistones.models

    f["model_2dof"] = str(Path(pistones.models.__file__).parent / "piston_2dof.py")   # the shipped 2-DOF script
    return f


# --------------------------------------------------------------------------- the table

#: bad parameter input shared by every command that reads the parameter set
PARAM_CASES = [
    (["--set", "contact.clearance=1"], "contact.clearance = 1.0"),
    (["--set", "contact.clearance=0.002"], "contact.clearance = 0.002"),
    (["--set", "engine.rpm=25000"], "engine.rpm = 25000.0"),
    (["--set", "nes.length=1"], "nes.length = 1.0"),
    (["--set", "piston.m_pis=-1"], "piston.m_pis = -1.0"),
    (["--set", "piston.a=0.03"], "piston.a = 0.03"),
    (["--set", "nes.bogus=1"], "nes.bogus"),
    (["--set", "contact.clearance=nan"], "contact.clearance = nan"),
    (["--set", "engine.bore=abc"], "engine.bore = 'abc'"),
    (["--set", "noequals"], "noequals"),
    (["--set", "gas.gamma=3"], "gas.gamma = 3.0"),
    (["--set", "nes.mass_ratio=150"], "nes.mass_ratio = 150.0"),
    (["--set", "engine.conrod=0.01"], "conrod = 0.01"),
    (["--set", "engine.conrod=0.02"], "engine.conrod = 0.02: must exceed the crank radius"),
    (["--set", "solver.rtol=2"], "solver.rtol = 2.0"),
    (["--set", "contact.e_mod=1e15"], "contact.e_mod = 1000000000000000.0"),
    (["--set", "engine.rpm=10"], "engine.rpm = 10.0"),
    (["--set", "run.output_step_deg=0.001"], "run.output_step_deg = 0.001"),
    (["--set", "solver.rtol=1e-16"], "solver.rtol = 1e-16"),
    (["--params", "{missing}"], "does_not_exist"),
    (["--params", "{binary_bin}"], "binary.bin"),
    (["--params", "{bad_toml}"], "bad.toml"),
    (["--params", "{unit_toml}"], "engine.bore"),
    (["--params", "{clearance_toml}"], "contact.clearance = 1.0"),
    # issue 27: regular files only, size-capped, parser limits
    (["--params", "{fifo}"], "is not a regular file"),
    (["--params", "/dev/zero"], "'/dev/zero' is not a regular file"),
    (["--params", "{huge_params_toml}"], "above the cap of 1 MiB"),
    (["--params", "{nested_toml}"], "nested.toml': nested too deeply"),
]

#: bad --pressure-trace files (commands with a run)
PRESSURE_CASES = [
    (["--pressure-trace", "{missing}"], "does_not_exist"),
    (["--pressure-trace", "{binary_bin}"], "binary.bin"),
    (["--pressure-trace", "{p3_csv}"], "p3.csv"),
    (["--pressure-trace", "{pnan_csv}"], "pnan.csv"),
    (["--pressure-trace", "{pword_csv}"], "pword.csv"),
    (["--pressure-trace", "{pfew_csv}"], "pfew.csv"),
    (["--pressure-trace", "{pdec_csv}"], "pdec.csv"),
    (["--pressure-trace", "{pshort_csv}"], "pshort.csv"),
    (["--pressure-trace", "{pneg_csv}"], "pneg.csv"),
    (["--pressure-trace", "{phuge_csv}"], "phuge.csv: pressure 1e+30 Pa at 360.0 deg"),
    # issue 27: regular files only, size-capped
    (["--pressure-trace", "/dev/urandom"], "'/dev/urandom' is not a regular file"),
    (["--pressure-trace", "{fifo}"], "is not a regular file"),
    (["--pressure-trace", "{ptrace_huge_csv}"], "above the cap of 16 MiB"),
]

#: minimal valid arguments of each command (besides --out)
BASE = {
    "simulate": ["--backend", "ode", "--cycles", "2", "--no-plots"],
    "validate": ["--cycles", "1", "--no-plots"],
    "sweep": ["--mass-ratios", "10", "--kt", "50", "--ct", "0.01", "--cycles", "2", "--eval-cycles", "2",
              "--quiet", "--workers", "1"],
    "select": ["--results", "{res_nosweep}", "--no-plots"],
    "friction": ["--cycles", "2", "--plot-designs", "none"],
    "speeds": ["--rpm", "3000", "--cycles", "2"],
    "nnm": ["--system", "duffing", "--max-steps", "2"],
    "fep": ["--no-cloud", "--backbone-kt", "0"],
    "optimise": ["--budget", "4", "--pop-size", "4", "--cycles", "2", "--eval-cycles", "2", "--no-plots", "--quiet",
                 "--workers", "1"],
    "reproduce": ["--only", "fep", "--cycles", "2"],
    "stability": ["--mass-ratios", "12.5", "--ct", "0.02:0.02:0.01", "--rpm", "3000", "--no-plots"],
    "sensitivity": ["--cycles", "4", "--vary", "engine.rpm", "--workers", "1", "--quiet", "--no-plots"],
    "lubrication": ["--mass-ratios", "12.5", "--kt", "40", "--ct", "0.02", "--cycles", "4", "--workers", "1",
                    "--quiet", "--no-plots"],
    "orbits": ["--design", "12.5:80:0.02", "--set", "contact.zeta=0.1", "--brute", "0", "--quiet", "--no-plots"],
    "alternatives": ["--cycles", "3", "--only", "clearance_m5um", "--contact", "dry", "--workers", "1", "--quiet",
                     "--no-plots"],
}
WITH_PARAMS = ["simulate", "validate", "sweep", "friction", "speeds", "fep", "optimise", "reproduce", "alternatives"]
WITH_PRESSURE = ["simulate", "validate", "sweep", "friction", "optimise", "select", "alternatives"]

SPECIFIC = [
    # orbits (issue 23): a range that does not bracket, a missing range, a design not EPS:KT:CT
    ("orbits", ["--continue", "ct", "--range", "0.03:0.05"], "does not bracket"),
    ("orbits", ["--continue", "ct"], "needs --range"),
    ("orbits", ["--design", "12.5:80"], "EPS:KT:CT"),
    ("orbits", ["--continue", "rpm", "--range", "abc"], "expected A:B"),
    ("orbits", ["--set", "contact.model=elastic"], "contact.model"),
    ("orbits", ["--set", "nes.c_t=nan"], "nes.c_t"),
    # alternatives (issue 22 item 2): the design, the names, the wet run length, the crank offset
    ("alternatives", ["--design", "bad"], "--design 'bad'"),
    ("alternatives", ["--only", "pin_offset_2mm"], "--only 'pin_offset_2mm'"),
    ("alternatives", ["--wet-cycles", "3", "--wet-eval-cycles", "4"], "--wet-eval-cycles 4"),
    ("alternatives", ["--crank-offset", "40"], "engine.crank_offset"),
    ("alternatives", ["--selection", "{missing}"], "--selection"),
    # simulate
    ("simulate", ["--rpm", "0"], "engine.rpm = 0.0"),
    ("simulate", ["--rpm", "30000"], "engine.rpm = 30000.0"),
    ("simulate", ["--cycles", "0"], "run.cycles"),
    ("simulate", ["--cycles", "1000000"], "run.cycles = 1000000"),
    ("simulate", ["--rod", "rigid"], "--rod"),
    ("simulate", ["--mass-ratio", "200"], "nes.mass_ratio = 200.0"),
    ("simulate", ["--kt", "-1"], "nes.k_t = -1.0"),
    ("simulate", ["--ct", "-1"], "nes.c_t = -1.0"),
    ("simulate", ["--model", "{missing}"], "does_not_exist"),
    ("simulate", ["--model", "{syntax_py}"], "syntax.py"),
    ("simulate", ["--model", "{raises_py}"], "raises.py"),
    ("simulate", ["--model", "{sysexit_py}"], "sysexit.py"),
    ("simulate", ["--model", "{nobuild_py}"], "nobuild.py"),
    ("simulate", ["--model", "{buildraises_py}"], "buildraises.py"),
    ("simulate", ["--model", "{buildexit_py}"], "buildexit.py"),
    ("simulate", ["--model", "{binary_bin}"], "binary"),
    ("simulate", ["--cycles", "many"], "many"),
    ("simulate", ["--format", "xls"], "xls"),
    ("simulate", ["--out", "{existing}"], "existing_file"),
    ("simulate", ["--out", "{existing}/sub"], "existing_file' is a file, not a folder"),
    ("simulate", ["--backend", "ode", "--model", "{model_2dof}"], "--model runs on the exudyn backend; drop --backend ode"),
    ("simulate", ["--backend", "ode", "--baseline-model", "{model_2dof}", "--compare"],
     "--baseline-model runs on the exudyn backend"),
    ("simulate", ["--formulation", "minimal"], "--formulation minimal"),
    ("simulate", ["--backend", "exudyn", "--nes", "--model", "{model_2dof}"], "--nes --model"),
    ("simulate", ["--backend", "exudyn", "--kt", "50", "--model", "{model_2dof}"], "builds no pendulum"),
    ("simulate", ["--set", "run.cycles=abc"], "run.cycles = 'abc'"),
    ("simulate", ["--set", "engine.rpm=25000", "--rpm", "3000"], "engine.rpm = 25000.0"),
    ("simulate", ["--set", "run.stat_cycles=1000000"], "--set run.stat_cycles=1000000 exceeds --cycles 2"),
    # validate
    ("validate", ["--step", "0"], "--step 0.0"),
    ("validate", ["--step", "5"], "--step 5.0"),
    ("validate", ["--cycles", "0"], "run.cycles = 0"),
    ("validate", ["--model", "{missing}"], "does_not_exist"),
    ("validate", ["--model", "{syntax_py}"], "syntax.py"),
    ("validate", ["--model", "{sysexit_py}"], "sysexit.py"),
    ("validate", ["--out", "{existing}"], "existing_file"),
    # sweep
    ("sweep", ["--mass-ratios", "abc"], "abc"),
    ("sweep", ["--mass-ratios", ","], "--mass-ratios ','"),
    ("sweep", ["--mass-ratios", "0,5"], "epsilon = 0.0"),
    ("sweep", ["--mass-ratios", "150"], "nes.mass_ratio = 150.0"),
    ("sweep", ["--kt", "10:5:1"], "10.0:5.0:1.0"),
    ("sweep", ["--kt", "0:1e12:1"], "1e+12"),
    ("sweep", ["--kt", "a:b:c"], "a:b:c"),
    ("sweep", ["--kt", "1:2"], "1:2"),
    ("sweep", ["--kt", "2e6"], "nes.k_t = 2000000.0"),
    ("sweep", ["--ct=-1:0:0.5"], "c_t = -1.0"),
    ("sweep", ["--ct", "0:0.04:0"], "0.0:0.04:0.0"),
    ("sweep", ["--mass-ratios", "1:100:0.1", "--kt", "0:1000:1", "--ct", "0:1:0.1"], "designs"),
    ("sweep", ["--max-designs", "0"], "--max-designs 0"),
    ("sweep", ["--eval-cycles", "5"], "--eval-cycles 5"),
    ("sweep", ["--keep-history", "abc"], "abc"),
    ("sweep", ["--workers", "0"], "--workers 0"),
    ("sweep", ["--scheduler", "garbage"], "'garbage'"),
    ("sweep", ["--scheduler", "tcp://host:99999"], "tcp://host:99999"),
    ("sweep", ["--model", "{missing}"], "does_not_exist"),
    ("sweep", ["--model", "{syntax_py}"], "syntax.py"),
    ("sweep", ["--model", "{raises_py}"], "raises.py"),
    ("sweep", ["--model", "{sysexit_py}"], "sysexit.py"),
    ("sweep", ["--model", "{buildraises_py}"], "buildraises.py"),
    ("sweep", ["--backend", "ode", "--model", "{syntax_py}"], "--backend ode"),
    ("sweep", ["--backend", "bogus"], "bogus"),
    ("sweep", ["--out", "{existing}"], "existing_file"),
    ("sweep", ["--out", "{existing}/sub/deeper"], "is a file, not a folder"),
    ("sweep", ["--scheduler", "tcp://127.0.0.1:1"], "--scheduler 'tcp://127.0.0.1:1': cannot connect"),
    ("sweep", ["--set", "run.cycles=abc"], "run.cycles = 'abc'"),
    ("sweep", ["--set", "run.stat_cycles=abc"], "run.stat_cycles = 'abc'"),
    # select
    ("select", ["--results", "{missing}"], "does_not_exist"),
    ("select", ["--results", "{res_nosweep}"], "res_nosweep"),
    ("select", ["--results", "{res_truncated}"], "res_truncated"),
    ("select", ["--results", "{res_empty}"], "res_empty"),
    ("select", ["--results", "{res_garbage}"], "res_garbage"),
    ("select", ["--results", "{res_foreign}"], "res_foreign"),
    ("select", ["--threshold", "2"], "--threshold 2.0"),
    ("select", ["--threshold", "nan"], "--threshold nan"),
    ("select", ["--confidence", "1"], "--confidence 1.0"),
    ("select", ["--confidence", "nan"], "--confidence nan"),
    ("select", ["--tie-tol", "nan"], "--tie-tol nan"),
    ("select", ["--tie-tol", "-1"], "--tie-tol -1.0"),
    ("select", ["--tie-tol", "inf"], "--tie-tol inf"),
    ("select", ["--eval-cycles", "1"], "--eval-cycles 1"),
    ("select", ["--plot-basis", "x"], "'x'"),
    ("select", ["--out", "{existing}"], "existing_file"),
    ("select", ["--out", "{existing}/sub"], "is a file, not a folder"),
    ("select", ["--holdout", "2", "--pressure-trace", "{missing}"], "does_not_exist"),
    # friction
    ("friction", ["--plot-designs", "abc"], "abc"),
    ("friction", ["--plot-designs", "1:2"], "1:2"),
    ("friction", ["--designs", "12.5:80"], "12.5:80"),
    ("friction", ["--designs", "150:80:0.02"], "nes.mass_ratio = 150.0"),
    ("friction", ["--designs", "nan:1:1"], "nan:1:1"),
    ("friction", ["--designs", "12.5:-80:0.02"], "nes.k_t = -80.0"),
    ("friction", ["--results", "{missing}"], "does_not_exist"),
    ("friction", ["--results", "{selres_garbage}"], "selres_garbage"),
    ("friction", ["--results", "{selres_none}"], "selres_none"),
    ("friction", ["--results", "{selres_binary}"], "selres_binary"),
    ("friction", ["--cycles", "0"], "--cycles 0"),
    ("friction", ["--mass-ratio", "200"], "nes.mass_ratio = 200.0"),
    ("friction", ["--rpm", "-5"], "engine.rpm = -5.0"),
    ("friction", ["--out", "{existing}"], "existing_file"),
    ("friction", ["--out", "{existing}/sub"], "is a file, not a folder"),
    ("friction", ["--basis", "mean"], "--basis mean applies to the optima of --results"),
    ("friction", ["--set", "run.stat_cycles=1000000"], "run.stat_cycles=1000000 exceeds --cycles 2"),
    ("friction", ["--set", "nes.k_t=abc", "--kt", "50"], "nes.k_t = 'abc'"),
    # speeds
    ("speeds", ["--rpm", "abc"], "abc"),
    ("speeds", ["--rpm", "5000:1000:500"], "5000:1000:500"),
    ("speeds", ["--rpm", "1000:5000:0"], "1000:5000:0"),
    ("speeds", ["--rpm", "0"], "'0'"),
    ("speeds", ["--rpm", "25000"], "engine.rpm = 25000.0"),
    ("speeds", ["--rpm", "1:100000:1"], "1:100000:1"),
    ("speeds", ["--workers", "0"], "--workers 0"),
    ("speeds", ["--cycles", "0"], "--cycles 0"),
    ("speeds", ["--kt", "-5"], "nes.k_t = -5.0"),
    ("speeds", ["--out", "{existing}"], "existing_file"),
    # nnm
    ("nnm", ["--system", "bogus"], "bogus"),
    ("nnm", ["--mode", "0"], "--mode 0"),
    ("nnm", ["--mode", "5"], "--mode 5"),
    ("nnm", ["--energy-range", "abc"], "abc"),
    ("nnm", ["--energy-range", "1:0.1"], "1:0.1"),
    ("nnm", ["--energy-range", "0:1"], "0:1"),
    ("nnm", ["--rtol", "0"], "--rtol 0.0"),
    ("nnm", ["--rtol", "1"], "--rtol 1.0"),
    ("nnm", ["--max-steps", "0"], "--max-steps"),
    ("nnm", ["--set", "k3"], "k3"),
    ("nnm", ["--system", "piston", "--set", "nes.length=1"], "nes.length = 1.0"),
    ("nnm", ["--system", "piston", "--set", "contact.clearance=1"], "contact.clearance = 1.0"),
    ("nnm", ["--system", "grounded-pendulum", "--params", "{binary_bin}"], "binary.bin"),
    ("nnm", ["--system", "grounded-pendulum", "--set", "nes.mass_ratio=-1"], "nes.mass_ratio = -1.0"),
    ("nnm", ["--out", "{existing}"], "existing_file"),
    # fep
    ("stability", ["--ct", "0.04:0:0.005"], "0.04:0.0:0.005"),
    ("stability", ["--ct", "0:0.04"], "0:0.04"),
    ("stability", ["--rpm", "abc"], "'abc'"),
    ("stability", ["--rpm", "-3000"], "-3000"),
    ("stability", ["--mass-ratios", "x"], "'x'"),
    ("stability", ["--mass-ratios", "0"], "0"),
    ("stability", ["--set", "nes.length=-1"], "nes.length"),
    ("lubrication", ["--confidence", "1.5"], "--confidence"),
    ("lubrication", ["--mass-ratios", "x"], "'x'"),
    ("lubrication", ["--ct", "0.04:0:0.005"], "0.04:0.0:0.005"),
    ("lubrication", ["--set", "lube.arc_deg=-5"], "lube.arc_deg"),
    ("lubrication", ["--eval-cycles", "9"], "--eval-cycles 9"),
    ("lubrication", ["--set", "contact.model=reynolds"], "--set contact.model=reynolds: lubrication sets contact.model"),
    ("lubrication", ["--set", "contact.model=hertz"], "drop the --set"),
    ("lubrication", ["--params", "{wet_toml}"], "wet.toml: sets contact.model = 'reynolds', but lubrication sets"),
    ("lubrication", ["--out", "{existing}/sub"], "is a file, not a folder"),
    ("lubrication", ["--kt", "abc", "--cycles", "2"], "'abc'"),
    ("sensitivity", ["--scheduler", "tcp://127.0.0.1:1"], "cannot connect"),
    ("sensitivity", ["--scheduler", "garbage"], "'garbage'"),
    ("sensitivity", ["--design", "1:2", "--cycles", "2"], "'1:2'"),
    ("sensitivity", ["--design", "1:2"], "'1:2'"),
    ("sensitivity", ["--design", "12.5:80:x"], "'12.5:80:x'"),
    ("sensitivity", ["--vary", "bogus.key"], "'bogus.key'"),
    ("sensitivity", ["--cycles", "0"], "run.cycles"),
    ("sensitivity", ["--set", "contact.clearance=1"], "contact.clearance"),
    ("fep", ["--backbone-kt", "abc"], "abc"),
    ("fep", ["--backbone-kt", "-1"], "'-1'"),
    ("fep", ["--backbone-kt", "nan"], "'nan'"),
    ("fep", ["--energy-range", "1:0"], "1:0"),
    ("fep", ["--cycles", "1"], "--cycles"),
    ("fep", ["--f-min", "0"], "--f-min"),
    ("fep", ["--f-min", "200"], "--f-min"),
    ("fep", ["--n-freq", "4"], "--n-freq"),
    ("fep", ["--n-freq", "100000000"], "--n-freq 100000000"),
    ("fep", ["--rpm", "25000"], "engine.rpm = 25000.0"),
    ("fep", ["--rpm", "0"], "engine.rpm = 0.0"),
    ("fep", ["--out", "{existing}"], "existing_file"),
    # optimise
    ("optimise", ["--pop-size", "2"], "--pop-size 2"),
    ("optimise", ["--pop-size", "1000000", "--budget", "1000000"], "--pop-size 1,000,000"),
    ("optimise", ["--budget", "2"], "--budget 2"),
    ("optimise", ["--budget", "10000000"], "--budget 10,000,000"),
    ("optimise", ["--workers", "0"], "--workers 0"),
    ("optimise", ["--seed", "-1"], "--seed -1"),
    ("optimise", ["--scheduler", "garbage"], "'garbage'"),
    ("optimise", ["--confidence", "1.5"], "--confidence 1.5"),
    ("optimise", ["--confidence", "nan"], "--confidence nan"),
    ("optimise", ["--mass-ratio-range", "abc"], "abc"),
    ("optimise", ["--mass-ratio-range", "20:5"], "20:5"),
    ("optimise", ["--mass-ratio-range", "0:5"], "0:5"),
    ("optimise", ["--mass-ratio-range", "5:150"], "nes.mass_ratio = 150.0"),
    ("optimise", ["--kt-range=-1:5"], "k_t"),
    ("optimise", ["--ct-range", "1:2:3"], "1:2:3"),
    ("optimise", ["--lt-range", "0.01:1"], "1 m"),
    ("optimise", ["--lt-range", "0:0.01"], "0.0:0.01"),
    ("optimise", ["--max-swing", "0"], "--max-swing 0.0"),
    ("optimise", ["--max-swing", "100"], "--max-swing 100.0"),
    ("optimise", ["--eval-cycles", "1"], "2 evaluated cycles"),
    ("optimise", ["--eval-cycles", "5"], "--eval-cycles 5"),
    ("optimise", ["--selection", "{missing}"], "does_not_exist"),
    ("optimise", ["--selection", "{binary_bin}"], "binary.bin"),
    ("optimise", ["--selection", "{sel_garbage_json}"], "sel_garbage.json"),
    ("optimise", ["--selection", "{sel_schema_json}"], "sel_schema.json"),
    ("optimise", ["--selection", "{sel_list_json}"], "sel_list.json"),
    ("optimise", ["--mass-ratio-range", "5:5", "--kt-range", "10:10", "--ct-range", "0:0"], "fixed"),
    ("optimise", ["--out", "{existing}"], "existing_file"),
    ("optimise", ["--out", "{existing}/sub"], "is a file, not a folder"),
    ("optimise", ["--scheduler", "tcp://127.0.0.1:1"], "cannot connect"),
    # reproduce
    ("reproduce", ["--workers", "0"], "--workers 0"),
    ("reproduce", ["--kt", "110:10:5"], "110.0:10.0:5.0"),
    ("reproduce", ["--kt", "abc"], "abc"),
    ("reproduce", ["--mass-ratios", "abc"], "abc"),
    ("reproduce", ["--ct", "0:0.04:0"], "0.0:0.04:0.0"),
    ("reproduce", ["--mass-ratios", "150"], "nes.mass_ratio = 150.0"),
    ("reproduce", ["--kt", "0:1e9:1"], "1e+09"),
    ("reproduce", ["--only", "bogus"], "bogus"),
    ("reproduce", ["--cycles", "1"], "--cycles 1"),
    ("reproduce", ["--cycles", "0"], "run.cycles = 0"),
    ("reproduce", ["--out", "{existing}"], "existing_file"),
    ("reproduce", ["--out", "{existing}/sub"], "is a file, not a folder"),
    ("reproduce", ["--only", ""], "--only '': an empty stage name; stages are histories,"),
    ("reproduce", ["--only", "histories,"], "--only 'histories,': an empty stage name"),
    ("reproduce", ["--only", " , "], "an empty stage name"),
    ("reproduce", ["--cycles", "1", "--only", "sweep,selection"], "for the sweep stage"),
    ("nnm", ["--out", "{existing}/sub"], "is a file, not a folder"),
    ("fep", ["--out", "{existing}/sub"], "is a file, not a folder"),
    ("stability", ["--out", "{existing}/sub"], "is a file, not a folder"),
    ("speeds", ["--out", "{existing}/sub"], "is a file, not a folder"),
    ("validate", ["--out", "{existing}/sub"], "is a file, not a folder"),
    # issue 27: model scripts and result folders are regular files, size-capped
    ("simulate", ["--model", "{fifo}"], "model script"),
    ("simulate", ["--model", "{model_huge_py}"], "above the cap of 1 MiB"),
    ("simulate", ["--model", "{model_dir_py}"], "is a folder, not a file"),
    ("simulate", ["--model", "{model_notmodel_py}"], "model script model_notmodel.py: build() must return a Model"),
    ("sweep", ["--model", "{model_notmodel_py}"], "model script model_notmodel.py: build() must return a Model"),
    ("select", ["--results", "{res_fifo}"], "sweep.nc' is not a regular file"),
    ("select", ["--results", "{res_noobjective}"], "lacks the objective(s) et_acc_max"),
    ("friction", ["--results", "{selres_fifo}"], "selection.json' is not a regular file"),
    ("friction", ["--results", "{selres_nan}"], "selection.json"),
    ("optimise", ["--selection", "{fifo}"], "is not a regular file"),
    ("optimise", ["--selection", "/dev/zero"], "is not a regular file"),
    # issue 27 item 10: range errors name the option and the value
    ("optimise", ["--ct-range=-1:0.02"], "--ct-range -1:0.02: c_t must be >= 0"),
    ("sweep", ["--kt", "10:5:1"], "--kt range 10.0:5.0:1.0: STOP must not be below START"),
    ("sweep", ["--ct", "0:0.04:0"], "--ct range 0.0:0.04:0.0: STEP must be > 0"),
    # issue 27 item 8: a history that cannot fit in memory is refused before the run
    ("simulate", ["--cycles", "100000"], "of memory for its history"),
    ("simulate", ["--cycles", "2000", "--set", "run.output_step_deg=0.01"], "of memory for its history"),
]

if os.path.isdir("/proc"):
    # /proc is a folder nobody, root included, can make a folder in: a permission check alone passes it
    SPECIFIC += [(cmd, ["--out", "/proc/pistones_review_out"], "--out '/proc/pistones_review_out': cannot be created")
                 for cmd in ("simulate", "sweep", "lubrication", "optimise", "friction")]

CASES = (
    # fep runs its cloud at its own --rpm (default 3500), so engine.rpm is not its input
    [(cmd, argv, frag) for cmd, (argv, frag) in itertools.product(WITH_PARAMS, PARAM_CASES)
     if not (cmd == "fep" and "engine.rpm" in argv[1])]
    + [(cmd, argv, frag) for cmd, (argv, frag) in itertools.product(WITH_PRESSURE, PRESSURE_CASES)]
    + SPECIFIC
)


def _ids():
    return [f"{cmd}-{i}-{'_'.join(a.strip('-').split('=')[0] for a in argv)[:40]}" for i, (cmd, argv, _) in enumerate(CASES)]


def test_table_is_large_and_covers_every_command():
    from pistones.analysis.cli import COMMANDS

    assert len(CASES) >= 150
    assert {c for c, _, _ in CASES} == set(COMMANDS)


def _fill(items, files):
    return [a.format(**files) if "{" in a else a for a in items]


def _later_wins(base, extra):
    """Options given in a case replace the same option of the base arguments."""
    opts = {a for a in extra if a.startswith("--")}
    if "--scheduler" in opts:                 # mutually exclusive with --workers
        opts.add("--workers")
    if opts & {"--model", "--baseline-model"}:  # a script runs on Exudyn: --backend ode with it is refused
        opts.add("--backend")
    out, skip = [], False
    for i, a in enumerate(base):
        if skip:
            skip = False
            continue
        if a in opts and a != "--set":
            skip = i + 1 < len(base) and not base[i + 1].startswith("--")
            continue
        out.append(a)
    return out


@pytest.mark.parametrize("cmd, argv, fragment", CASES, ids=_ids())
def test_bad_input(cmd, argv, fragment, files, tmp_path, capsys):
    argv = _fill(argv, files)
    out = tmp_path / "out_never_written"
    base = _later_wins(_fill(BASE[cmd], files), argv)
    full = [cmd, *base, *argv]
    if "--out" not in argv:
        full += ["--out", str(out)]
    before = sorted(p.name for p in tmp_path.iterdir())
    try:
        rc = main(full)
    except SystemExit as exc:      # argparse's own usage errors
        rc = exc.code
    err = capsys.readouterr().err.strip()
    assert rc == 2, f"exit {rc}: {err}"
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert fragment in err, err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    if "--out" in argv:
        assert open(files["existing"]).read() == "user data\n"


# --------------------------------------------------------------------------- whole command lines

#: cases the base arguments above cannot express (they would add --eval-cycles or --out):
#: (argv, fragment the one line must hold, fragment it must not hold)
FULL_CASES = [
    # the short-run rule leaves one evaluated cycle: name the --cycles the user gave, not --eval-cycles
    (["optimise", "--budget", "4", "--pop-size", "4", "--cycles", "2", "--no-plots", "--quiet", "--workers", "1"],
     "--cycles 2 leaves 1 evaluated cycle; the objectives need at least 2", "(--eval-cycles)"),
    (["lubrication", "--mass-ratios", "12.5", "--kt", "40", "--ct", "0.02", "--cycles", "2", "--workers", "1",
      "--quiet", "--no-plots"], "--cycles 2 leaves 1 evaluated cycle; the intervals need at least 2", "(--eval-cycles,"),
    (["sensitivity", "--cycles", "2", "--vary", "engine.rpm", "--workers", "1", "--quiet", "--no-plots"],
     "--cycles 2 leaves 1 evaluated cycle", "(--eval-cycles,"),
    (["sensitivity", "--set", "run.cycles=2", "--vary", "engine.rpm", "--workers", "1", "--quiet", "--no-plots"],
     "--set run.cycles=2 leaves 1 evaluated cycle", "(--eval-cycles,"),
    (["optimise", "--budget", "4", "--pop-size", "4", "--cycles", "4", "--set", "run.stat_cycles=1", "--no-plots",
      "--quiet", "--workers", "1"], "--set run.stat_cycles=1: the objectives need at least 2 evaluated cycles", None),
    # the options' syntax is checked before the cycle count (which would hide it)
    (["optimise", "--budget", "4", "--pop-size", "4", "--kt-range", "abc", "--cycles", "2", "--no-plots", "--quiet",
      "--workers", "1"], "--kt-range 'abc'", "evaluated cycle"),
    # a select without --out writes into --results: a file there is named as --results
    (["select", "--results", "{existing}", "--no-plots"], "--results '", "--out"),
    # the cycle check names the stage that needs two cycles, and only stages that will run
    (["reproduce", "--cycles", "1", "--only", "fep,sweep"], "for the fep stage", "optimis"),
    # issue 27 item 10: a CSV error does not quote the file's content (any file's first line)
    (["simulate", "--backend", "ode", "--cycles", "2", "--no-plots", "--pressure-trace", "{passwd_csv}"],
     "passwd.csv line 1: expected 2 columns", "root:"),
    # a 500 kB value comes back cut, not as a 500,000-character line (the length is asserted below)
    (["simulate", "--backend", "ode", "--cycles", "2", "--no-plots", "--params", "{longvalue_toml}"],
     "engine.bore", "y" * 1000),
]


def _full_id(case):
    return "-".join(a.strip("-{}") for a in case[0][:3])[:40]


@pytest.mark.parametrize("argv, fragment, absent", FULL_CASES, ids=[f"{i}-{_full_id(c)}" for i, c in enumerate(FULL_CASES)])
def test_bad_input_full(argv, fragment, absent, files, tmp_path, capsys):
    argv = _fill(argv, files)
    out = tmp_path / "out_never_written"
    full = argv if ("--out" in argv or argv[0] == "select") else [*argv, "--out", str(out)]
    before = sorted(p.name for p in tmp_path.iterdir())
    try:
        rc = main(full)
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err.strip()
    assert rc == 2, f"exit {rc}: {err}"
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert fragment in err, err
    assert absent is None or absent not in err, err
    assert len(err) <= 1000, f"{len(err)}-character error line"
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert open(files["existing"]).read() == "user data\n"


def test_reproduce_checks_cycles_only_for_the_stages_that_run():
    """``--cycles 1`` suits the stages that need one cycle; only a selected stage needing two refuses it."""
    import argparse

    from pistones.analysis.errors import UsageError
    from pistones.analysis.cli.reproduce import STAGES, _check_stage_options
    from pistones.models.params import load_params

    args = argparse.Namespace(workers=1, cycles=1, quick=True, grid_eps=None, grid_kt=None, grid_ct=None)
    params = load_params(None, {})
    _check_stage_options(args, params, ["histories", "validation", "friction", "speeds", "stability", "selection"])
    with pytest.raises(UsageError, match="for the optimise stage"):
        _check_stage_options(args, params, ["histories", "optimise"])
    with pytest.raises(UsageError, match="for the sweep stage"):
        _check_stage_options(args, params, STAGES)


def test_diesel_peak_pressure_trace_accepted(tmp_path):
    """The trace bound refuses garbage, not engines: a 250-bar peak (a loaded diesel) passes the check."""
    from types import SimpleNamespace

    from pistones.analysis.cli.common import pressure_from_args
    from pistones.models.pressure import TRACE_MAX_PA, read_pressure_csv

    trace = tmp_path / "diesel.csv"
    trace.write_text("".join(f"{a},{2.5e7 if a == 370 else 1e5}\n" for a in range(0, 730, 10)))
    assert pressure_from_args(SimpleNamespace(pressure_trace=str(trace))) is not None
    assert TRACE_MAX_PA >= 4 * 2.5e7
    # the bound lives in the loader, so the Python API refuses the same garbage as the CLI
    huge = tmp_path / "huge.csv"
    huge.write_text("".join(f"{a},{1e30 if a == 360 else 1e5}\n" for a in range(0, 730, 10)))
    with pytest.raises(ParameterError, match=r"huge.csv: pressure 1e\+30 Pa at 360.0 deg is implausible"):
        read_pressure_csv(huge)


# --------------------------------------------------------------------------- issue 21: the lube keys (helper film)

@pytest.fixture(scope="module")
def lube_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("lube")
    ls = 0.025
    f = {}
    f["order"] = d / "order.csv"
    f["order"].write_text("y,drop\n0,30e-6\n0.012,0\n0.010,1e-6\n0.025,30e-6\n")
    f["short"] = d / "short.csv"
    f["short"].write_text("y,drop\n0,30e-6\n0.02,1e-6\n")
    f["header"] = d / "header.csv"
    f["header"].write_text("axial,drop\n0,0\n0.025,0\n")
    f["grid"] = d / "grid.npz"
    n = 5 * 9
    np.savez(f["grid"], C=np.eye(n) * 1e-11, n_circ=4, n_axial=8)
    assert ls == 0.025
    return {k: str(v) for k, v in f.items()}


LUBE_CASES = [
    (["--set", "lube.liner_film=-1e-6"], "lube.liner_film = -1e-06"),
    (["--set", "lube.liner_film=0"], "lube.liner_film = 0.0"),
    (["--set", "lube.skirt_stiffness=0"], "lube.skirt_stiffness = 0.0"),
    (["--set", "lube.skirt_stiffness=-5e10"], "lube.skirt_stiffness = -5"),
    (["--set", "lube.hot_clearance_change=-30e-6"], "lube.hot_clearance_change = -3e-05"),
    (["--set", "lube.cavitation=elrod"], "lube.cavitation = 'elrod'"),
    (["--set", "lube.supply=dry"], "lube.supply = 'dry'"),
    (["--set", "lube.supply=liner-film"], "lube.supply = 'liner-film' with lube.cavitation = 'swift-stieber'"),
    (["--set", "lube.supply=liner-film", "--set", "lube.cavitation=mass-conserving", "--set", "lube.liner_film=-2e-6"],
     "lube.liner_film = -2e-06"),
    (["--set", "lube.profile_file={order}"], "order.csv: axial positions out of order"),
    (["--set", "lube.profile_file={short}"], "short.csv: covers y = 0 .. 0.02 m"),
    (["--set", "lube.profile_file={header}"], "header.csv: line 1"),
    (["--set", "lube.profile_file=/nonexistent/p.csv"], "/nonexistent/p.csv"),
    (["--set", "lube.compliance_file={grid}"], "grid.npz: made for a 4 x 8 film grid"),
]


@pytest.mark.parametrize("argv, fragment", LUBE_CASES, ids=[c[0][1].split("=")[0] + str(i) for i, c in enumerate(LUBE_CASES)])
def test_bad_lube_input(argv, fragment, lube_files, tmp_path, capsys):
    argv = [a.format(**lube_files) for a in argv]
    out = tmp_path / "out_never_written"
    rc = main(["simulate", "--backend", "ode", "--cycles", "1", "--no-plots", *argv, "--set", "contact.model=reynolds",
               "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2, f"exit {rc}: {err}"
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert fragment in err, err
    assert not out.exists()


def test_compliance_matrix_refused_in_a_quasi_static_wet_run(tmp_path, capsys):
    # the quasi-static wet film couples the Winkler wall node by node (issue 21 item 3); the compliance matrix
    # needs the dynamic (content) film, lube.elasticity = dynamic (docs/lubrication.md s.11.3.6)
    comp = tmp_path / "c.npz"
    np.savez(comp, C=np.eye(9 * 17) * 1e-11, n_circ=8, n_axial=16)
    out = tmp_path / "o"
    rc = main(["simulate", "--backend", "ode", "--cycles", "1", "--no-plots", "--set", "lube.skirt=elastic",
               "--set", f"lube.compliance_file={comp}", "--set", "contact.model=reynolds", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "lube.compliance_file = " in err and "Winkler skirt only" in err and len(err.splitlines()) == 1
    assert "lube.elasticity = 'dynamic'" in err
    assert not out.exists()


def test_compliance_matrix_not_mirror_symmetric_refused(tmp_path, capsys):
    # the dynamic film solves half a side: the matrix must be mirror-symmetric about the side's axis
    c = np.eye(9 * 17) * 1e-11
    c[0, 1] = 2e-12
    comp = tmp_path / "skew.npz"
    np.savez(comp, C=c, n_circ=8, n_axial=16)
    out = tmp_path / "o"
    rc = main(["simulate", "--backend", "ode", "--cycles", "1", "--no-plots", "--set", "contact.model=reynolds",
               "--set", "lube.skirt=elastic", "--set", "lube.elasticity=dynamic", "--set",
               "lube.cavitation=mass-conserving", "--set", f"lube.compliance_file={comp}", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "skew.npz: not mirror-symmetric" in err and len(err.splitlines()) == 1, err
    assert not out.exists()


def test_elastic_skirt_refused_by_exudyn(tmp_path, capsys):
    """Exudyn has the dynamic elastic skirt only: the quasi-static one (the default lube.elasticity) is refused."""
    out = tmp_path / "o"
    rc = main(["simulate", "--backend", "exudyn", "--cycles", "1", "--no-plots", "--set", "lube.skirt=elastic",
               "--set", "contact.model=reynolds", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "lube.elasticity = 'quasi-static' with lube.skirt = 'elastic'" in err
    assert "lube.elasticity=dynamic" in err and "--backend ode" in err
    assert len(err.splitlines()) == 1 and not out.exists()


@pytest.mark.parametrize("sets, needle", [
    (["lube.elasticity=dynamic"], "lube.elasticity = 'dynamic' with lube.skirt = 'rigid'"),
    (["lube.elasticity=dynamic", "lube.skirt=elastic"],
     "lube.elasticity = 'dynamic' with lube.cavitation = 'swift-stieber'"),
    (["lube.elasticity=static"], "lube.elasticity"),
])
def test_dynamic_elasticity_bad_combinations_refused(tmp_path, capsys, sets, needle):
    out = tmp_path / "o"
    args = ["simulate", "--backend", "ode", "--cycles", "1", "--no-plots", "--set", "contact.model=reynolds",
            "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    rc = main(args)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and needle in err and len(err.splitlines()) == 1
    assert not out.exists()
