"""Rigid-body backends behind one protocol; contact queries and contact stacks.

Knows nothing of :mod:`fluid` or :mod:`cosim`.
"""
