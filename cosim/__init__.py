"""Coupled fluid–rigid scenes: scenes, the effect plan, the run loop, output.

The only package that imports both :mod:`fluid` and :mod:`rigid`.
"""

__version__ = "0.1.0"
