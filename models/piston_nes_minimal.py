"""The 3-DOF piston + pendulum NES model (SPEC s.4) in minimal coordinates: copy and edit me.

Same protocol as ``piston_2dof_minimal.py``; the pendulum design is ``params.nes``.
"""
from pistones.models.components.minimal import MinimalPiston


def build(mbs, params, table):
    return MinimalPiston(mbs, params, table, nes=True)
