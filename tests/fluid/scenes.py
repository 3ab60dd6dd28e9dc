"""Small fluid scenes shared by the tests: the ones of :mod:`fluid.validation`."""

from fluid.validation import fluid_speeds, still_tank, submerged_box

__all__ = ["fluid_speeds", "still_tank", "submerged_box"]
