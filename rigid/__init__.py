"""Rigid-body backends behind one protocol; contact queries and contact stacks.

Knows nothing of :mod:`fluid` or :mod:`cosim`. ``pybullet`` is imported only by
:mod:`rigid.pybullet_backend`, when a PyBullet backend is made.
"""

from .protocol import BACKENDS, FEATURES, RigidBackend, make_backend
from .stack import SLIP_SPEED, ContactStack, contact_stack
from .types import (BoxSpec, Contact, FrictionPairs, SpecError, check_friction,
                    combine_friction, pair_friction)

__all__ = ["BACKENDS", "FEATURES", "SLIP_SPEED", "BoxSpec", "Contact", "ContactStack", "FrictionPairs",
           "RigidBackend",
           "SpecError", "check_friction", "combine_friction", "contact_stack", "make_backend",
           "pair_friction"]
