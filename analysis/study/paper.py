"""The seed paper's tables and claims, written once (docs/model.md s.10).

Every module that compares with the paper (the sweep's history designs, the selection's
tables, the optimiser's comparison, the friction and stability commands, the report) reads
them here.
"""
from __future__ import annotations

#: Table 1: the optimum NES design per mass ratio, epsilon (%) -> (k_t Nm/rad^3, c_t Nms/rad);
#: None = NA (the paper gives no optimum at 15 %)
TABLE1 = {5.0: (20.0, 0.005), 7.5: (80.0, 0.01), 10.0: (105.0, 0.01), 12.5: (80.0, 0.02),
          15.0: None, 17.5: (40.0, 0.025), 20.0: (60.0, 0.035)}
#: Table 2: epsilon (%) -> mean improvement (%) of severity, NoI, ET at the Table 1 optimum
TABLE2 = {5.0: (8.11, 7.69, 3.94), 7.5: (8.98, 17.42, 6.15), 10.0: (9.14, 21.55, 5.57),
          12.5: (13.60, 34.03, 11.20), 17.5: (11.89, 33.80, 8.29), 20.0: (14.77, 37.94, 13.50)}
#: feasible designs (of the 189 per mass ratio) the paper reports
FEASIBLE = {7.5: 84, 12.5: 12}

#: Table 1's optima as ``(epsilon, k_t, c_t)`` triples (the NA row left out)
OPTIMA = tuple((eps, *design) for eps, design in TABLE1.items() if design is not None)
#: the same optima as a design list ``EPS:KT:CT,...`` (the form of ``--designs``)
TABLE1_DESIGNS = ",".join(f"{eps:g}:{k_t:g}:{c_t:g}" for eps, k_t, c_t in OPTIMA)
#: the design of the paper's Fig. 18 (Fig. 17's, 12.5:80:0.02, is the default nes group)
FIG18_DESIGN = "20:60:0.035"
