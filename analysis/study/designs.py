"""NES designs as users name them: ``mass_ratio:k_t:c_t`` lists and a design study's ``selection.json``."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from pistones.models.params import ParameterError

@dataclass(frozen=True)
class Design:
    """One NES design: mass ratio (%), cubic stiffness k_t (Nm/rad^3), damping c_t (Nms/rad)."""

    mass_ratio: float
    k_t: float
    c_t: float
    source: str = "cli"

    @property
    def key(self) -> tuple[float, float, float]:
        """``(mass_ratio, k_t, c_t)`` in %, Nm/rad^3, Nms/rad."""
        return (self.mass_ratio, self.k_t, self.c_t)

    @property
    def label(self) -> str:
        """File-name-safe label, e.g. ``eps12.5_kt80_ct0.02``."""
        return f"eps{self.mass_ratio:g}_kt{self.k_t:g}_ct{self.c_t:g}"

    @property
    def title(self) -> str:
        """Plot title, e.g. ``NES 12.5 % (k_t 80, c_t 0.02)``."""
        return f"NES {self.mass_ratio:g} % (k_t {self.k_t:g}, c_t {self.c_t:g})"

    def apply(self, params):
        """``params`` with this design's ``nes.*`` values (validated)."""
        return params.with_values({"nes.mass_ratio": self.mass_ratio, "nes.k_t": self.k_t,
                                   "nes.c_t": self.c_t}, source=f"design {self.source}")


def parse_designs(text: str, option: str = "--designs", source: str = "cli") -> list[Design]:
    """Parse ``"12.5:80:0.02,20:60:0.035"`` (mass_ratio:k_t:c_t, comma-separated)."""
    out = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        parts = item.split(":")
        try:
            if len(parts) != 3:
                raise ValueError
            eps, kt, ct = (float(x) for x in parts)
        except ValueError:
            raise ParameterError(f"{option} {item!r}: expected mass_ratio:k_t:c_t, e.g. 12.5:80:0.02") from None
        if not all(math.isfinite(v) for v in (eps, kt, ct)):
            raise ParameterError(f"{option} {item!r}: values must be finite")
        out.append(Design(eps, kt, ct, source))
    return out


def read_selection(results_dir, basis: str = "last") -> list[Design]:
    """The optimum per mass ratio from a design study's ``selection.json``.

    The design study's schema ``pistones.selection/1`` (docs/design_study.md) lists
    ``mass_ratios``, each with ``epsilon`` and an ``optimum`` (selected on the last-cycle
    improvements, the paper's procedure: ``basis="last"``) and an ``optimum_multicycle``
    (on the multi-cycle means: ``basis="mean"``); NA optima are skipped. Also accepted, for
    hand-written files: a list of entries, or a mapping holding one under ``optima``, ``selection``
    or ``designs``, or a mapping keyed by mass ratio; each entry gives ``mass_ratio``
    (or ``epsilon``), ``k_t`` and ``c_t``. Entries whose ``k_t`` is null (NA: no feasible
    design) are skipped.
    """
    from pistones.models.params import MAX_JSON_BYTES, check_input_file

    path = Path(results_dir) / "selection.json"
    if path.exists() or path.is_symlink():
        check_input_file(path, "--results: selection file", MAX_JSON_BYTES)   # a regular file, size-capped
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParameterError(f"--results {str(results_dir)!r}: cannot read selection.json ({exc.strerror})") from None
    except json.JSONDecodeError as exc:
        raise ParameterError(f"--results: malformed {path}: {exc}") from None
    except UnicodeDecodeError:
        raise ParameterError(f"--results: {path} is not UTF-8 text (a binary file?)") from None
    if isinstance(doc, dict) and isinstance(doc.get("mass_ratios"), list):
        key = "optimum" if basis == "last" else "optimum_multicycle"
        entries = [dict(rec.get(key) or {}, mass_ratio=rec.get("epsilon"))
                   for rec in doc["mass_ratios"] if isinstance(rec, dict)]
    else:
        entries = doc
    if isinstance(entries, dict):
        for key in ("optima", "selection", "designs"):
            if key in entries:
                entries = entries[key]
                break
    if isinstance(entries, dict):
        entries = [dict(v, mass_ratio=v.get("mass_ratio", k)) if isinstance(v, dict) else None
                   for k, v in entries.items()]
    designs = []
    for e in entries if isinstance(entries, list) else []:
        if not isinstance(e, dict):
            continue
        eps = e.get("mass_ratio", e.get("epsilon"))
        kt, ct = e.get("k_t"), e.get("c_t")
        if eps is None or kt is None or ct is None:
            continue
        try:
            values = (float(eps), float(kt), float(ct))
            if not all(math.isfinite(v) for v in values):
                raise ValueError("not finite")
            designs.append(Design(*values, f"selection.json ({basis})"))
        except (TypeError, ValueError):
            raise ParameterError(f"--results: bad entry in {path}: {str(e)[:200]}") from None
    if not designs:
        raise ParameterError(f"--results: no optimum (mass_ratio, k_t, c_t) found in {path}")
    return designs
