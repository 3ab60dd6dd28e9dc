"""Numerical and physical settings of the MPS solver (one frozen dataclass).

Defaults follow Koshizuka & Oka (1996) and MPS-Basic; the mixed source term is
Tanaka & Masunaga (2010). Every value is validated when the object is made.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .lattice import Lattice

PRESSURE_SOURCES = ("standard", "mixed")
PRECONDITIONERS = ("deflation", "jacobi", "none")
WALLS = ("particles", "surfaces")
DEVICES = ("cpu", "cuda")


@dataclass(frozen=True)
class Settings:
    """Settings of :class:`fluid.Solver`. SI units throughout.

    Attributes:
        spacing: initial particle spacing l0 (m).
        dimension: 2 (x–z plane, y ignored) or 3.
        density: fluid density ρ (kg/m³).
        viscosity: dynamic viscosity μ (Pa·s); 0 turns the viscous term off.
        gravity: gravitational acceleration (m/s²), always three components.
        radius_density: r_e of number density, gradient and divergence, in l0.
        radius_laplacian: r_e of the Laplacian (viscosity and PPE), in l0;
            ``None`` means 3.1 in 2D and 2.1 in 3D.
        surface_beta: free surface where n* < β n0.
        surface_asymmetry: a particle below β n0 (but not below half of it)
            is still inside the fluid when its neighbours surround it:
            ``|Σ_j w_ij r_ij/|r_ij|| / n0`` below this value (0 on a full
            lattice, 0.25–0.32 on a flat free surface; the rarefied interior
            particles that plain β marks stay ≤ 0.05 in still water,
            docs/results/validation.md). A false surface particle drops the
            pressure around it to 0 for a step. ``None`` turns the test off.
        pressure_source: ``"standard"`` (number-density deviation) or
            ``"mixed"`` (velocity divergence plus a weak density term).
        gradient_correction: the pressure gradient is multiplied by the
            inverse moment matrix (exact for linear fields; Khayyer & Gotoh
            2011) at particles whose matrix determinant exceeds this value
            (1 on a full lattice; the free surface stays plain); 0 turns the
            correction off. It stops the wall-driven circulation of plain MPS in
            still water (docs/results/validation.md).
        relaxation_standard: γ of the standard source (MPS-Basic: 0.2).
        relaxation_mixed: γ of the mixed source (Tanaka & Masunaga: 0.01–0.05).
        compressibility: κ on the PPE diagonal (1/Pa); water: 0.45e-9.
        solver_tolerance: PCG stops at ‖r‖₂ ≤ tol·‖b‖₂.
        max_iterations: PCG iteration cap per solve.
        preconditioner: ``"deflation"`` (Jacobi-PCG deflated by one constant
            per cubic subdomain of ``deflation_cell``: iterations that do not
            grow with refinement), ``"jacobi"`` or ``"none"`` (plain CG).
        deflation_cell: edge of the deflation subdomains, in l0.
        clamp_negative_pressure: set p < 0 to 0 after each solve.
        collision: apply the short-range collision model.
        collision_distance: pairs closer than this (in l0) collide.
        restitution: restitution coefficient of the collision model.
        courant: cap on u_max·Δt/l0; longer steps are split into substeps.
        wall_layers: boundary layers in the PPE (WALL or BODY); the rest of a
            wall or body is DUMMY.
        neighbor_skin: extra radius of the Verlet neighbour list (in l0); the
            list is rebuilt when a particle has moved half of it.
        dormancy: leave still water far from every disturbance out of the
            work until a disturbance comes near (:mod:`fluid.boundaries.dormancy`).
        dormancy_margin: how near (in l0) a disturbance wakes a region.
        dormancy_speed: FLUID faster than this (m/s) is a disturbance.
        dormancy_after: the regions are chosen at the first step at or after
            this time (s); until then everything is awake.
        walls: ``"particles"`` (the domain's walls are layers of WALL and
            DUMMY particles) or ``"surfaces"`` (its closed faces are planes
            without particles, whose share of each sum comes from wall-weight
            tables, :mod:`fluid.boundaries.surfaces`, and so are the fixed
            boxes a :class:`fluid.Solver` is given; experimental).
        device: ``"cpu"`` (:class:`fluid.Solver`, Numba's threads) or
            ``"cuda"`` (``fluid.gpu.CudaSolver``: the step on a CUDA GPU,
            experimental; docs/explanation/gpu.md); :func:`fluid.make_solver`
            makes the one it names.
    """

    spacing: float = 0.1
    dimension: int = 3
    density: float = 1000.0
    viscosity: float = 0.001
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    radius_density: float = 2.1
    radius_laplacian: float | None = None
    surface_beta: float = 0.97
    surface_asymmetry: float | None = 0.08
    pressure_source: str = "mixed"
    gradient_correction: float = 0.98
    relaxation_standard: float = 0.2
    relaxation_mixed: float = 0.01
    compressibility: float = 0.45e-9
    solver_tolerance: float = 1e-6
    max_iterations: int = 2000
    preconditioner: str = "deflation"
    deflation_cell: float = 6.0
    clamp_negative_pressure: bool = True
    collision: bool = True
    collision_distance: float = 0.85
    restitution: float = 0.2
    courant: float = 0.2
    wall_layers: int = 2
    neighbor_skin: float = 0.3
    dormancy: bool = False
    dormancy_margin: float = 20.0
    dormancy_speed: float = 0.5
    dormancy_after: float = 0.05
    walls: str = "particles"
    device: str = "cpu"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gravity", tuple(float(g) for g in self.gravity))
        _validate(self)

    @property
    def laplacian_radius(self) -> float:
        """r_e of the Laplacian in units of l0, resolved from the dimension."""
        if self.radius_laplacian is not None:
            return self.radius_laplacian
        return 3.1 if self.dimension == 2 else 2.1

    @property
    def max_radius(self) -> float:
        """The largest interaction radius, in units of l0."""
        return max(self.radius_density, self.laplacian_radius)

    @property
    def lattice(self) -> Lattice:
        """The particle lattice of these settings (l0, dimension, wall layers,
        the largest r_e)."""
        return Lattice(self.spacing, self.dimension, self.wall_layers, self.max_radius)

    @property
    def relaxation(self) -> float:
        """γ of the selected pressure source."""
        if self.pressure_source == "standard":
            return self.relaxation_standard
        return self.relaxation_mixed

    @property
    def kinematic_viscosity(self) -> float:
        """ν = μ/ρ (m²/s)."""
        return self.viscosity / self.density


class SettingError(ValueError):
    """An invalid setting; ``name`` is the :class:`Settings` field."""

    def __init__(self, name: str, problem: str, value: object):
        self.name = name
        self.problem = f"{problem} (got {value!r})"
        super().__init__(f"setting '{name}' {self.problem}")


def _require(condition: bool, name: str, problem: str, value: object) -> None:
    if not condition:
        raise SettingError(name, problem, value)


def _finite_positive(s: Settings, name: str) -> None:
    value = getattr(s, name)
    ok = isinstance(value, (int, float)) and math.isfinite(value) and value > 0
    _require(ok, name, "must be a finite number > 0", value)


def _validate(s: Settings) -> None:
    """Raise SettingError naming the first invalid setting."""
    for name in ("spacing", "density", "radius_density", "compressibility",
                 "solver_tolerance", "courant", "collision_distance"):
        _finite_positive(s, name)
    _require(s.courant <= 1.0, "courant", "must lie in (0, 1]", s.courant)
    _require(s.dimension in (2, 3), "dimension", "must be 2 or 3", s.dimension)
    _require(isinstance(s.viscosity, (int, float)) and math.isfinite(s.viscosity)
             and s.viscosity >= 0, "viscosity", "must be a finite number >= 0", s.viscosity)
    _require(len(s.gravity) == 3 and all(math.isfinite(g) for g in s.gravity),
             "gravity", "must be three finite numbers", s.gravity)
    if s.radius_laplacian is not None:
        _finite_positive(s, "radius_laplacian")
    _require(s.radius_density > 1.0, "radius_density", "must exceed 1 (in units of l0)",
             s.radius_density)
    _require(s.laplacian_radius > 1.0, "radius_laplacian", "must exceed 1 (in units of l0)",
             s.laplacian_radius)
    _require(0.0 < s.surface_beta < 1.0, "surface_beta", "must lie in (0, 1)", s.surface_beta)
    if s.surface_asymmetry is not None:
        _finite_positive(s, "surface_asymmetry")
    _require(isinstance(s.gradient_correction, (int, float))
             and 0.0 <= s.gradient_correction < 1.0, "gradient_correction",
             "must lie in [0, 1) (0: off)", s.gradient_correction)
    _require(s.pressure_source in PRESSURE_SOURCES, "pressure_source",
             f"must be one of {PRESSURE_SOURCES}", s.pressure_source)
    _require(0.0 <= s.relaxation_standard <= 1.0, "relaxation_standard",
             "must lie in [0, 1]", s.relaxation_standard)
    _require(0.0 <= s.relaxation_mixed <= 1.0, "relaxation_mixed",
             "must lie in [0, 1]", s.relaxation_mixed)
    _require(isinstance(s.max_iterations, int) and 0 < s.max_iterations <= 10 ** 9,
             "max_iterations", "must be an integer from 1 to 10^9", s.max_iterations)
    _require(s.preconditioner in PRECONDITIONERS, "preconditioner",
             f"must be one of {PRECONDITIONERS}", s.preconditioner)
    _require(s.walls in WALLS, "walls", f"must be one of {WALLS}", s.walls)
    _require(s.device in DEVICES, "device", f"must be one of {DEVICES}", s.device)
    _finite_positive(s, "deflation_cell")
    _require(isinstance(s.dormancy, bool), "dormancy", "must be true or false", s.dormancy)
    _finite_positive(s, "dormancy_margin")
    _finite_positive(s, "dormancy_speed")
    _require(isinstance(s.dormancy_after, (int, float)) and math.isfinite(s.dormancy_after)
             and s.dormancy_after >= 0, "dormancy_after", "must be a finite number >= 0",
             s.dormancy_after)
    _require(s.collision_distance < 1.0, "collision_distance", "must be below 1 (in l0)",
             s.collision_distance)
    _require(0.0 <= s.restitution <= 1.0, "restitution", "must lie in [0, 1]", s.restitution)
    _require(isinstance(s.wall_layers, int) and 1 <= s.wall_layers <= 100, "wall_layers",
             "must be an integer from 1 to 100", s.wall_layers)
    _require(math.isfinite(s.neighbor_skin) and s.neighbor_skin >= 0, "neighbor_skin",
             "must be a finite number >= 0", s.neighbor_skin)
