"""The result of an NNM continuation: one branch (backbone) of periodic orbits."""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: columns every branch CSV starts with (the CLI contract); per-DOF initial states follow
CSV_COLUMNS = ("energy", "period", "frequency_rad_s", "frequency_hz", "stable", "max_multiplier_modulus")


@dataclass(frozen=True)
class Branch:
    """A branch of nonlinear normal modes, ordered along the continuation.

    Attributes
    ----------
    system : str
        Name of the system.
    mode : int
        Linear mode the branch starts from (1 = lowest frequency).
    dof_names, units : tuple of str
        Coordinates and their units.
    energy : ndarray, shape (n_points,)
        Total mechanical energy of the orbit (J), the system's exact energy.
    period : ndarray, shape (n_points,)
        Period (s).
    q0, v0 : ndarray, shape (n_points, n_dof)
        Initial state (a turning point of the phase coordinate), in ``units`` and per second.
    multipliers : ndarray of complex, shape (n_points, 2 n_dof)
        Floquet multipliers, sorted by modulus.
    stable : ndarray of bool, shape (n_points,)
        All non-trivial multipliers within ``stability_tol`` of the unit circle.
    linear_frequency_rad_s : float
        Eigenfrequency of the starting linear mode (rad/s).
    parameters : dict
        Parameters of the system that produced the branch.
    success : bool
    message : str
    nfev : int
        Right-hand-side evaluations of the state + variational equations.
    n_rejected : int
        Continuation steps retried with a smaller step.
    """

    system: str
    mode: int
    dof_names: tuple
    units: tuple
    energy: np.ndarray
    period: np.ndarray
    q0: np.ndarray
    v0: np.ndarray
    multipliers: np.ndarray
    stable: np.ndarray
    linear_frequency_rad_s: float
    parameters: dict = field(default_factory=dict)
    success: bool = True
    message: str = ""
    nfev: int = 0
    n_rejected: int = 0

    @property
    def frequency_rad_s(self) -> np.ndarray:
        """Angular frequency ``2 pi / T`` of each point (rad/s), shape (n_points,)."""
        return 2.0 * math.pi / self.period

    @property
    def frequency_hz(self) -> np.ndarray:
        """Frequency ``1 / T`` of each point (Hz), shape (n_points,)."""
        return 1.0 / self.period

    @property
    def n_points(self) -> int:
        """Number of converged points on the branch."""
        return len(self.energy)

    @property
    def max_multiplier_modulus(self) -> np.ndarray:
        """Largest Floquet-multiplier modulus of each point (-), shape (n_points,); > 1 is unstable."""
        return np.abs(self.multipliers).max(axis=1) if self.n_points else np.zeros(0)

    def columns(self) -> dict[str, np.ndarray]:
        """The CSV table as ``{column: values}``."""
        cols = {
            "energy": self.energy,
            "period": self.period,
            "frequency_rad_s": self.frequency_rad_s,
            "frequency_hz": self.frequency_hz,
            "stable": self.stable.astype(int),
            "max_multiplier_modulus": self.max_multiplier_modulus,
        }
        for j, name in enumerate(self.dof_names):
            cols[f"q0_{name}"] = self.q0[:, j]
        for j, name in enumerate(self.dof_names):
            cols[f"v0_{name}"] = self.v0[:, j]
        return cols

    def csv_text(self) -> str:
        """The branch table as CSV text (columns :data:`CSV_COLUMNS`, floats round-trip exactly)."""
        import io

        cols = self.columns()
        buf = io.StringIO(newline="")
        w = csv.writer(buf)
        w.writerow(cols)
        for i in range(self.n_points):
            w.writerow([int(v[i]) if k == "stable" else repr(float(v[i])) for k, v in cols.items()])
        return buf.getvalue()

    def to_csv(self, path) -> Path:
        """Write :meth:`csv_text` to ``path`` (plainly; the CLI writes through its atomic, space-checked writer)."""
        path = Path(path)
        path.write_text(self.csv_text(), newline="")
        return path

    def summary(self) -> dict:
        """Small JSON-serialisable description (no arrays)."""
        return {
            "system": self.system, "mode": self.mode, "dof_names": list(self.dof_names),
            "units": list(self.units), "parameters": self.parameters,
            "linear_frequency_rad_s": self.linear_frequency_rad_s,
            "linear_frequency_hz": self.linear_frequency_rad_s / (2 * math.pi),
            "n_points": self.n_points,
            "energy_range_J": [float(self.energy.min()), float(self.energy.max())] if self.n_points else [],
            "n_unstable": int((~self.stable).sum()), "success": self.success, "message": self.message,
            "nfev": self.nfev, "n_rejected": self.n_rejected,
        }


def read_branch_csv(path):
    """Read a branch table back as ``{column: ndarray}`` (for plotting saved runs)."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], np.array(rows[1:], float).reshape(-1, len(rows[0]))
    return {h: body[:, i] for i, h in enumerate(head)}
