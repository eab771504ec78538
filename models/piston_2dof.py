"""The 2-DOF piston model (docs/model.md s.3) assembled from components: copy and edit me.

Run an edited copy with ``pistones simulate --model path/to/copy.py``. The script protocol
(docs/exudyn.md): a function ``build(mbs, params, table) -> Model`` that adds everything to
the Exudyn system ``mbs`` and returns the :class:`~pistones.models.components.base.Model`;
``params`` is the validated parameter set, ``table`` the cylinder-pressure table.
"""
from pistones.models.components import CrankDrive, GasLoad, Model, Pin, Piston, SkirtContact, SkirtFilm


def build(mbs, params, table, *, linkage: str = "reduced", film_jacobian: str = "analytic"):
    """Add the 2-DOF piston model to ``mbs`` and return it.

    Parameters
    ----------
    mbs : exudyn.MainSystem
        An empty Exudyn system; everything is added to it.
    params : pistones.models.Params
        The validated parameter set (geometry, masses, contact, engine speed).
    table : pistones.models.PressureTable
        The cylinder pressure over the cycle (Pa against crank angle in deg): the Wiebe model
        or a measured trace.
    linkage : {"reduced", "distance", "rigid_rod"}, default "reduced"
        How the crank drives the pin (:class:`~pistones.models.components.CrankDrive`):
        ``"reduced"`` is the massless rod of docs/model.md s.3 exactly, the others model the
        rod as a distance constraint or a rigid body (``engine.rod_*``, docs/exudyn.md).
    film_jacobian : {"analytic", "numerical"}, default "analytic"
        ``contact.model = "reynolds"`` only: who differentiates the film loads for Newton
        (:class:`~pistones.models.components.SkirtFilm`).

    Returns
    -------
    Model
        The piston (skirt coordinates ``e_t``, ``e_b``), the four corner contacts A-D (or,
        with ``contact.model = "reynolds"``, the oil film ``SkirtFilm`` and no corners), the
        gas load and the crank drive; the backend reads its sensors out.
    """
    piston = Piston(mbs, params)
    pin = Pin(mbs, piston, params)
    gas = GasLoad(mbs, piston.gas_marker, params, table)
    if params.contact.model == "reynolds":
        # the lubricated skirt (docs/lubrication.md) instead of the four dry corners
        film, contacts = SkirtFilm(mbs, piston, params, linkage=linkage, jacobian=film_jacobian), {}
    else:
        film = None
        contacts = {corner: SkirtContact(mbs, piston, params, corner) for corner in "ABCD"}
    crank = CrankDrive(mbs, piston, params, gas, carried=[piston, pin], kind=linkage)
    return Model(piston=piston, contacts=contacts, gas=gas, crank=crank, parts=[pin], film=film)

#: solver settings of ``python models/piston_2dof.py [--view]`` (a short standalone run with Exudyn's
#: generalized-alpha; each is an option: --end-deg, --step-deg, --spectral-radius, --newton-rtol).
#: ``pistones simulate --model`` imports build() only and uses the backend's settings instead.
SOLVER = {"end_deg": 180.0, "step_deg": 0.01, "spectral_radius": 1.0, "newton_rtol": 1e-8}

if __name__ == "__main__":
    from pistones.models.components.standalone import main

    raise SystemExit(main(build, SOLVER, __doc__))
