"""Studies of one paper or experiment, apart from the coupling core.

The rule: nothing a run needs imports this package (``cosim run``, ``cosim
plan``, :func:`cosim.run` and the readers never load it); it may import
anything. What is here:

- :mod:`.accuracy_cost`: the accuracy–cost sweep behind ``cosim study``;
- :mod:`.fluid_problems`: the fluid solver's validation problems (dam
  break, still water, a submerged box, the exact shallow-water bore);
- :mod:`.validation`: coupled validation scenes (a block in a tank, the
  2D bore on a block, the free bore, light bodies);
- :mod:`.findings`: what the paper reports (F2–F4) read from a run file;
- :mod:`.loads`: Yeh & Petroff's bore on a column against their experiment;
- :mod:`.convergence`: observed order and Richardson extrapolation;
- :mod:`.references`: the published experiments and computations;
- ``data/``: digitised experiment series with their source lines.
"""
