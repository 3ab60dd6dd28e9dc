"""The experiments and computations the studies compare with, as published.

- Martin & Moyce (1952), *An experimental study of the collapse of liquid
  columns on a rigid horizontal plane*: a water column a wide and 2a high
  (a = 2.25 in) released on a dry floor; surge front and residual height.
- Koshizuka & Oka (1996), *Moving-particle semi-implicit method for
  fragmentation of incompressible fluid*: a column L = 0.146 m wide and 2L
  high; their experiment and their MPS computation are two different series.

How the dam break is compared with them (the release offset, the windows) is
explained in docs/explanation/cases.md.
"""

import numpy as np

G = 9.81
#: Martin & Moyce 1952: surge front Z = x/a at T = t√(2g/a)
MM_FRONT = np.array([[0.41, 1.11], [0.84, 1.22], [1.19, 1.44], [1.43, 1.67], [1.63, 1.89],
                     [1.83, 2.11], [1.98, 2.33], [2.20, 2.56], [2.32, 2.78], [2.51, 3.00],
                     [2.65, 3.22], [2.83, 3.44], [2.98, 3.67], [3.11, 3.89], [3.33, 4.11]])
#: Martin & Moyce 1952: residual column height H = h/(2a) at τ = t√(g/a)
MM_HEIGHT = np.array([[0.56, 0.94], [0.77, 0.89], [0.93, 0.83], [1.08, 0.78], [1.28, 0.72],
                      [1.46, 0.67], [1.66, 0.61], [1.84, 0.56], [2.00, 0.50], [2.21, 0.44],
                      [2.45, 0.39], [2.70, 0.33], [3.06, 0.28], [3.44, 0.22], [4.20, 0.17],
                      [5.25, 0.11], [7.40, 0.06]])
#: Koshizuka & Oka 1996, their experiment: x/L at T = t√(2g/L)
KO_EXPERIMENT = np.array([[0.381, 1.111], [0.769, 1.252], [1.153, 1.505], [1.537, 1.892],
                          [1.935, 2.241], [2.323, 2.615], [2.719, 3.003], [3.096, 3.624]])
#: Koshizuka & Oka 1996, their MPS computation (digitised): x/L at T = t√(2g/L)
KO_MPS = np.array([[0.000, 1.002], [0.227, 1.019], [0.416, 1.091], [0.591, 1.205],
                   [0.778, 1.351], [0.958, 1.512], [1.095, 1.637], [1.226, 1.771],
                   [1.381, 1.931], [1.536, 2.100], [1.684, 2.268], [1.858, 2.480],
                   [2.043, 2.707], [2.278, 3.004], [2.451, 3.251], [2.604, 3.481],
                   [2.752, 3.700], [2.943, 3.997]])
#: release offset in T: an experiment's gate takes time to clear, a simulation
#: releases the column at t = 0; published comparisons shift by 0.175–0.25
RELEASE_OFFSET = 0.25
#: T window of the late front speed dZ/dT
SPEED_WINDOW = (1.5, 3.3)
#: T window of the comparison with Koshizuka & Oka's computation
KO_MPS_WINDOW = (0.9, 2.9)
