"""The 2-DOF piston model (docs/model.md s.3) in minimal coordinates: copy and edit me.

Same protocol as ``piston_2dof.py`` (docs/exudyn.md): ``build(mbs, params, table)`` adds the
model to ``mbs`` and returns it. Here the whole model is one constraint-free Exudyn item
(:class:`~pistones.models.components.minimal.MinimalPiston`), so the backend integrates it
with Exudyn's adaptive DOPRI5 at ``params.solver.rtol``/``atol``. The contact points are
editable: ``contacts={name: (side, height above the pin in m)}``.
"""
from pistones.models.components.minimal import MinimalPiston


def build(mbs, params, table):
    """Assemble the 2-DOF piston model as one constraint-free item.

    Parameters
    ----------
    mbs : exudyn MainSystem
        The system to add the item to (fresh, from the backend).
    params : Params
        The parameter set (engine, piston, contact groups).
    table : PressureTable
        The cylinder pressure the gas force follows.

    Returns
    -------
    MinimalPiston
        The model; Exudyn's adaptive DOPRI5 integrates it at ``solver.rtol``/``atol``.
    """
    return MinimalPiston(mbs, params, table, nes=False)

#: solver settings of ``python models/piston_2dof_minimal.py [--view]`` (a short standalone run with Exudyn's
#: DOPRI5 in crank-angle time; each is an option: --end-deg, --rtol, --atol).
#: ``pistones simulate --model`` imports build() only and uses the backend's settings instead.
SOLVER = {"end_deg": 180.0, "rtol": 1e-8, "atol": 1e-12}

if __name__ == "__main__":
    from pistones.models.components.standalone import main

    raise SystemExit(main(build, SOLVER, __doc__))
