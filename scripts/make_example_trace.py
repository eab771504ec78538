"""Write examples/pressure_trace.csv: a synthetic cylinder-pressure trace in the measured-trace format.

    python scripts/make_example_trace.py

It is the single-zone Wiebe model of the default parameter set at part load (gas.q_in = 600 J
instead of 900 J), sampled every 1 deg of crank angle over 0..720 deg, as a measurement
would be: two columns, crank angle (deg) and pressure (Pa), with a header line. It stands in
for a measured trace in the README's example (`pistones simulate --pressure-trace ...`).
"""
from pathlib import Path

import numpy as np

from pistones.models import default_params, wiebe_pressure

OUT = Path(__file__).resolve().parent.parent / "examples" / "pressure_trace.csv"


def main() -> None:
    p = default_params().with_values({"gas.q_in": 600.0}, source="example trace: part load")
    table = wiebe_pressure(p.engine, p.gas)
    theta = np.arange(0.0, 721.0, 1.0)
    pressure = np.asarray(table.at_cycle_angle(theta), float)
    lines = ["crank_angle_deg,pressure_Pa"] + [f"{t:.1f},{v:.1f}" for t, v in zip(theta, pressure)]
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text("\n".join(lines) + "\n")
    print(f"wrote {OUT} ({len(theta)} rows, peak {pressure.max() / 1e5:.2f} bar at {theta[pressure.argmax()]:g} deg)")


if __name__ == "__main__":
    main()
