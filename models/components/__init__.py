"""Model components: the shared force laws and (issue 3) the Exudyn building blocks."""
from .laws import hertz_force, rebind, torsion_torque

__all__ = ["hertz_force", "rebind", "torsion_torque"]
