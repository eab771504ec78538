"""The 2-DOF piston model (SPEC s.3) in minimal coordinates: copy and edit me.

Same protocol as ``piston_2dof.py`` (docs/exudyn.md): ``build(mbs, params, table)`` adds the
model to ``mbs`` and returns it. Here the whole model is one constraint-free Exudyn item
(:class:`~pistones.models.components.minimal.MinimalPiston`), so the backend integrates it
with Exudyn's adaptive DOPRI5 at ``params.solver.rtol``/``atol``. The contact points are
editable: ``contacts={name: (side, height above the pin in m)}``.
"""
from pistones.models.components.minimal import MinimalPiston


def build(mbs, params, table):
    return MinimalPiston(mbs, params, table, nes=False)
