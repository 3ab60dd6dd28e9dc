"""Rigid-body backends behind one protocol; contact queries and contact stacks.

Knows nothing of :mod:`fluid` or :mod:`cosim`. ``pybullet`` is imported only by
:mod:`rigid.pybullet_backend` and ``mujoco`` only by :mod:`rigid.mujoco_backend`,
when a backend of theirs is made.
"""

from .protocol import BACKENDS, ENGINES, FEATURES, RigidBackend, make_backend, unavailable
from .stack import SLIP_SPEED, ContactStack, contact_stack
from .types import (BoxSpec, Contact, FrictionPairs, SpecError, check_friction,
                    combine_friction, pair_friction)

__all__ = ["BACKENDS", "ENGINES", "FEATURES", "SLIP_SPEED", "BoxSpec", "Contact", "ContactStack",
           "FrictionPairs", "RigidBackend", "SpecError", "check_friction", "combine_friction",
           "contact_stack", "make_backend", "pair_friction", "unavailable"]
