"""The 3-DOF piston + pendulum NES model (docs/model.md s.4) assembled from components: copy and edit me.

Same protocol as ``piston_2dof.py``; the pendulum design is ``params.nes`` (mass ratio,
length, k_t, c_t).
"""
from pistones.models.components import (CrankDrive, GasLoad, Model, PendulumNES, Pin, Piston, SkirtContact,
                                        SkirtFilm, TorsionSpring)


def build(mbs, params, table, *, linkage: str = "reduced", film_jacobian: str = "analytic"):
    """Add the 3-DOF piston + pendulum NES model to ``mbs`` and return it.

    Parameters
    ----------
    mbs : exudyn.MainSystem
        An empty Exudyn system; everything is added to it.
    params : pistones.models.Params
        The validated parameter set; ``params.nes`` is the pendulum design (mass ratio in %,
        length in m, ``k_t`` in Nm/rad^3, ``c_t`` in Nms/rad).
    table : pistones.models.PressureTable
        The cylinder pressure over the cycle (Pa against crank angle in deg).
    linkage : {"reduced", "distance", "rigid_rod"}, default "reduced"
        How the crank drives the pin, as in ``piston_2dof.build``; the pin also carries the
        pendulum bob axially.
    film_jacobian : {"analytic", "numerical"}, default "analytic"
        ``contact.model = "reynolds"`` only, as in ``piston_2dof.build``.

    Returns
    -------
    Model
        As the 2-DOF model, plus the pendulum (reported as ``gamma``, rad) and the torsion
        spring-damper between pendulum and piston.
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
    pendulum = PendulumNES(mbs, piston.pin_marker, piston.reference, params.m_t, params.nes.length,
                           params.engine.gravity, pin_velocity=piston.initial_velocity)
    spring = TorsionSpring(mbs, piston.rotation_marker, pendulum.rotation_marker, params.nes.k_t, params.nes.c_t,
                           pivot_mu_r=params.nes.pivot_friction * params.nes.pivot_radius, absorber=pendulum,
                           gravity=params.engine.gravity)
    crank = CrankDrive(mbs, piston, params, gas, carried=[piston, pin, pendulum], kind=linkage)
    return Model(piston=piston, contacts=contacts, gas=gas, crank=crank, pendulums=[pendulum], parts=[pin, spring],
                 film=film)

#: solver settings of ``python models/piston_nes.py [--view]`` (a short standalone run with Exudyn's
#: generalized-alpha; each is an option: --end-deg, --step-deg, --spectral-radius, --newton-rtol).
#: ``pistones simulate --model`` imports build() only and uses the backend's settings instead.
SOLVER = {"end_deg": 180.0, "step_deg": 0.01, "spectral_radius": 1.0, "newton_rtol": 1e-8}

if __name__ == "__main__":
    from pistones.models.components.standalone import main

    raise SystemExit(main(build, SOLVER, __doc__))
