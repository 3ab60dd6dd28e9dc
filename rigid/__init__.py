"""Rigid-body backends behind one protocol; contact queries and contact stacks.

Knows nothing of :mod:`fluid` or :mod:`cosim`. ``pybullet`` is imported only by
:mod:`rigid.pybullet_backend` and ``mujoco`` only by :mod:`rigid.mujoco_backend`,
when a backend of theirs is made; :mod:`rigid.registry` names the backends.
"""

from .protocol import FEATURES, RigidBackend, make_backend
from .registry import REGISTRY, Engine, backends, engine, register, unavailable
from .stack import SLIP_SPEED, ContactStack, contact_stack
from .types import (BoxSpec, Contact, FrictionPairs, SpecError, check_friction,
                    combine_friction, pair_friction, point_velocity, tangential)

__all__ = ["FEATURES", "REGISTRY", "SLIP_SPEED", "BoxSpec", "Contact", "ContactStack", "Engine",
           "FrictionPairs", "RigidBackend", "SpecError", "backends", "check_friction",
           "combine_friction", "contact_stack", "engine", "make_backend", "pair_friction",
           "point_velocity", "register", "tangential", "unavailable"]
