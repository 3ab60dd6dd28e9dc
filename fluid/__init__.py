"""MPS (moving particle semi-implicit) fluid solver in Numba, for d = 2 and 3.

Knows nothing of rigid-body engines or scenes: body particles are boundary
particles whose positions and velocities the caller sets (:func:`place_bodies`).
Each boundary (walls, domain faces, inflow, bodies, dormancy) is a part of
:mod:`fluid.boundaries`; the kernels take named structures (:mod:`fluid.args`).
"""

from .boundaries import BodyFrames, Inflow, body_wrenches, initial_buffer, place_bodies
from .boundaries.surfaces import Box
from .geometry import (Domain, WaterBox, fill_box, fill_boxes, fill_boxes_count, solid_box,
                       solid_box_count, tank, tank_count, tank_domain)
from .kinds import Kind
from .lattice import Lattice
from .settings import SettingError, Settings
from .solver import AdvanceInfo, PressureRoles, PressureSystem, Solver, StepInfo, make_solver
from .state import ParticleState, SimulationError, concatenate, make_state

__all__ = [
    "AdvanceInfo", "BodyFrames", "Box", "Domain", "Inflow", "Kind", "Lattice", "ParticleState",
    "PressureRoles", "PressureSystem", "SettingError", "Settings", "SimulationError", "Solver",
    "StepInfo", "WaterBox", "body_wrenches", "concatenate", "fill_box", "fill_boxes",
    "fill_boxes_count", "initial_buffer", "make_solver", "make_state", "place_bodies",
    "solid_box",
    "solid_box_count", "tank", "tank_count", "tank_domain",
]
