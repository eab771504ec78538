"""The 2-DOF piston model (docs/model.md s.3) assembled from components: copy and edit me.

Run an edited copy with ``pistones simulate --model path/to/copy.py``. The script protocol
(docs/exudyn.md): a function ``build(mbs, params, table) -> Model`` that adds everything to
the Exudyn system ``mbs`` and returns the :class:`~pistones.models.components.base.Model`;
``params`` is the validated parameter set, ``table`` the cylinder-pressure table.
"""
from pistones.models.components import CrankDrive, GasLoad, Model, Pin, Piston, SkirtContact


def build(mbs, params, table, *, linkage: str = "reduced"):
    piston = Piston(mbs, params)
    pin = Pin(mbs, piston, params)
    gas = GasLoad(mbs, piston.pin_marker, params, table)
    contacts = {corner: SkirtContact(mbs, piston, params, corner) for corner in "ABCD"}
    crank = CrankDrive(mbs, piston, params, gas, carried=[piston, pin], kind=linkage)
    return Model(piston=piston, contacts=contacts, gas=gas, crank=crank, parts=[pin])
