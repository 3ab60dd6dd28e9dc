"""Small coupled scenes shared by the cosim tests: those of :mod:`cosim.validation`."""

from cosim.validation import (bore_on_block, column_on_block, drop_light_box, gaps_3d,
                              mechanical_energy, tank_with_block)

__all__ = ["bore_on_block", "column_on_block", "drop_light_box", "gaps_3d",
           "mechanical_energy", "tank_with_block"]
