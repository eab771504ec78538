"""The piston with a rotor absorber instead of the pendulum: the users' example of an edited model.

This file is ``piston_nes.py`` copied and edited in one place, as a user would do it
(docs/exudyn.md, "Editing a model"): the ``PendulumNES`` (a point mass ``L_t`` below the pin,
which the pin's acceleration swings) is replaced by a ``RotorAbsorber``, a centroidal rotor
of the same mass ``m_t`` and inertia ``m_t rho^2`` turning on the pin, coupled to the piston by
the same cubic spring and damper. The reciprocating field acts at the rotor's centre and
cannot drive it (docs/stability.md). Everything else -- piston, pin, gas load, contacts or
oil film, crank drive -- is untouched. ``pistones simulate --backend exudyn --absorber rotor``
runs this script; ``--model models/piston_rotor.py`` runs it explicitly.
"""
from pistones.models.components import (CrankDrive, GasLoad, Model, Pin, Piston, RotorAbsorber, SkirtContact,
                                        SkirtFilm, TorsionSpring)


def build(mbs, params, table, *, linkage: str = "reduced", film_jacobian: str = "analytic"):
    """Add the piston + rotor absorber model to ``mbs`` and return it.

    Parameters
    ----------
    mbs : exudyn.MainSystem
        An empty Exudyn system; everything is added to it.
    params : pistones.models.Params
        The validated parameter set; ``params.nes`` is the absorber design (mass ratio in %,
        ``rotor_gyration`` in m, ``k_t`` in Nm/rad^3, ``c_t`` in Nms/rad).
    table : pistones.models.PressureTable
        The cylinder pressure over the cycle (Pa against crank angle in deg).
    linkage, film_jacobian
        As in ``piston_nes.build``.

    Returns
    -------
    Model
        As ``piston_nes.build``, with the rotor (reported as ``gamma``, rad) in place of the pendulum.
    """
    piston = Piston(mbs, params)
    pin = Pin(mbs, piston, params)
    gas = GasLoad(mbs, piston.gas_marker, params, table)
    if params.contact.model == "reynolds":
        film, contacts = SkirtFilm(mbs, piston, params, linkage=linkage, jacobian=film_jacobian), {}
    else:
        film = None
        contacts = {corner: SkirtContact(mbs, piston, params, corner) for corner in "ABCD"}
    # the edit: a rotor centred on the pin instead of the pendulum below it
    rotor = RotorAbsorber(mbs, piston.pin_marker, piston.reference,
                          params.m_t, params.nes.rotor_gyration, params.engine.gravity)
    spring = TorsionSpring(mbs, piston.rotation_marker, rotor.rotation_marker, params.nes.k_t, params.nes.c_t,
                           pivot_mu_r=params.nes.pivot_friction * params.nes.pivot_radius, absorber=rotor,
                           gravity=params.engine.gravity)
    crank = CrankDrive(mbs, piston, params, gas, carried=[piston, pin, rotor], kind=linkage)
    return Model(piston=piston, contacts=contacts, gas=gas, crank=crank, pendulums=[rotor], parts=[pin, spring],
                 film=film)

#: solver settings of ``python models/piston_rotor.py [--view]`` (a short standalone run with Exudyn's
#: generalized-alpha; each is an option: --end-deg, --step-deg, --spectral-radius, --newton-rtol).
#: ``pistones simulate --model`` imports build() only and uses the backend's settings instead.
SOLVER = {"end_deg": 180.0, "step_deg": 0.01, "spectral_radius": 1.0, "newton_rtol": 1e-8}

if __name__ == "__main__":
    from pistones.models.components.standalone import main

    raise SystemExit(main(build, SOLVER, __doc__))
