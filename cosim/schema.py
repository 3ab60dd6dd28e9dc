"""The scene schema: the TOML contract of docs/reference/scene.md as Python dataclasses.

The bottom of :mod:`cosim`: it imports no other module of the package. It
parses tables, keys and types (each problem a :class:`SceneError` naming the
key) and writes a scene back as TOML; the whole scene — blocks in the
channel, friction pairs, engines — is checked by :mod:`cosim.scene`, which
every loader goes through.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
import pathlib
from dataclasses import dataclass, field, fields

import fluid

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

Vector = tuple[float, float, float]
Pair = tuple[str, str]


class SceneError(ValueError):
    """An invalid scene; the message starts with the offending key."""


@dataclass(frozen=True)
class SceneInfo:
    """[scene]: name; dimension 2 (x–z plane) or 3; end_time (s)."""

    name: str = "scene"
    dimension: int = 3
    end_time: float = 5.5


#: fluid.Settings keys a scene may set in [numerics] (the physical ones come from [fluid])
NUMERIC_KEYS = tuple(f.name for f in fields(fluid.Settings)
                     if f.name not in ("dimension", "density", "viscosity", "gravity"))


@dataclass(frozen=True)
class Numerics:
    """[numerics]: the step ``dt`` (s), the uplift model of contact faces,
    ``fixed_block_forces`` (also compute the fluid wrench on fixed blocks, to
    record the load they take), ``fixed_blocks`` (a fixed block as particles,
    or as a box surface with ``walls = "surfaces"``; experimental), and in
    ``fluid`` the :class:`fluid.Settings`
    keys the scene sets (spacing, courant, pressure_source, …), converted to
    their types; :attr:`Scene.settings` is the resolved Settings."""

    dt: float = 0.005
    uplift: bool = True
    fixed_block_forces: bool = False
    fixed_blocks: str = "particles"
    fluid: dict = field(default_factory=dict)


@dataclass(frozen=True)
class FluidProps:
    """[fluid]: density (kg/m³), dynamic viscosity (Pa·s), gravity (m/s²)."""

    density: float = 1000.0
    viscosity: float = 0.001
    gravity: Vector = (0.0, 0.0, -9.81)


@dataclass(frozen=True)
class Channel:
    """[channel]: an open-top box, floor at z = 0, walls ``height`` tall (m)."""

    length: float = 41.0
    width: float = 5.0
    height: float = 2.0
    static_friction: float = 0.4
    dynamic_friction: float = 0.3


@dataclass(frozen=True)
class Water:
    """[[water]]: a box of fluid (m) with a velocity (m/s); boxes are unioned."""

    min: Vector
    max: Vector
    velocity: Vector = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class InflowSpec:
    """[inflow]: the plane x (m) keeps receiving ``depth`` (m) at ``velocity`` (m/s)."""

    x: float = 0.0
    depth: float = 1.0
    velocity: float = 2.5


@dataclass(frozen=True)
class Block:
    """[[block]]: a concrete block, ``motion`` "dynamic" or "fixed"."""

    name: str
    size: Vector
    center: Vector
    density: float = 2300.0
    motion: str = "dynamic"
    static_friction: float = 0.4
    dynamic_friction: float = 0.3


@dataclass(frozen=True)
class Friction:
    """[[friction]]: the (μs, μd) of a pair of surfaces instead of the geometric
    mean of theirs; each side of ``pair`` a kind (block, floor, wall) or a
    block's name (cosim.friction)."""

    pair: Pair
    static: float
    dynamic: float


@dataclass(frozen=True)
class RigidSpec:
    """[rigid]: backend "pybullet" or "reference"; rigid substeps per step."""

    backend: str = "pybullet"
    substeps: int = 1


@dataclass(frozen=True)
class OutputSpec:
    """[output]: HDF5 path; frame interval ``every`` (s); a checkpoint every
    ``checkpoint_every`` s of simulated time (and on Ctrl-C or SIGTERM)."""

    path: str = ""
    every: float = 0.1
    checkpoint_every: float = 1.0


@dataclass(frozen=True)
class Scene:
    """A whole scene; see docs/reference/scene.md for the TOML form."""

    info: SceneInfo = SceneInfo()
    numerics: Numerics = Numerics()
    fluid: FluidProps = FluidProps()
    channel: Channel = Channel()
    water: tuple[Water, ...] = ()
    inflow: InflowSpec | None = None
    block: tuple[Block, ...] = ()
    friction: tuple[Friction, ...] = ()
    rigid: RigidSpec = RigidSpec()
    output: OutputSpec = OutputSpec()
    source: str = field(default="", compare=False)

    @property
    def dimension(self) -> int:
        return self.info.dimension

    @property
    def dynamic_blocks(self) -> tuple[Block, ...]:
        return tuple(b for b in self.block if b.motion == "dynamic")

    @functools.cached_property
    def settings(self) -> fluid.Settings:
        """The :class:`fluid.Settings` of this scene: [numerics] with [fluid]'s
        physics and [scene]'s dimension, parsed once (validation builds it)."""
        return fluid.Settings(dimension=self.dimension, density=self.fluid.density,
                              viscosity=self.fluid.viscosity, gravity=self.fluid.gravity,
                              **self.numerics.fluid)


# ------------------------------------------------------------------ parsing
def _number(value, key, integer=False):
    ok = isinstance(value, int) if integer else isinstance(value, (int, float))
    if isinstance(value, bool) or not ok or not math.isfinite(value):
        raise SceneError(f"{key}: must be {'an integer' if integer else 'a number'} "
                         f"(got {value!r})")
    return int(value) if integer else float(value)


def _vector(value, key):
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise SceneError(f"{key}: must be three numbers (got {value!r})")
    return tuple(_number(v, f"{key}[{k}]") for k, v in enumerate(value))


def _convert(value, annotation: str, key: str):
    if annotation == "float":
        return _number(value, key)
    if annotation == "int":
        return _number(value, key, integer=True)
    if annotation == "bool":
        if not isinstance(value, bool):
            raise SceneError(f"{key}: must be true or false (got {value!r})")
        return value
    if annotation == "str":
        if not isinstance(value, str):
            raise SceneError(f"{key}: must be a string (got {value!r})")
        return value
    if annotation == "Vector":
        return _vector(value, key)
    if annotation == "Pair":
        if not (isinstance(value, (list, tuple)) and len(value) == 2
                and all(isinstance(v, str) for v in value)):
            raise SceneError(f"{key}: must be two names, e.g. [\"block\", \"floor\"] "
                             f"(got {value!r})")
        return tuple(value)
    raise AssertionError(annotation)


def _section(cls, table, key):
    if not isinstance(table, dict):
        raise SceneError(f"{key}: must be a table (got {table!r})")
    known = {f.name: f for f in fields(cls)}
    values = {}
    for name, value in table.items():
        if name not in known:
            raise SceneError(f"{key}.{name}: unknown key (known: {', '.join(known)})")
        values[name] = _convert(value, known[name].type, f"{key}.{name}")
    missing = [f.name for f in fields(cls) if f.name not in values
               and f.default is dataclasses.MISSING]
    if missing:
        raise SceneError(f"{key}.{missing[0]}: required")
    return cls(**values)


def _numerics(table):
    if not isinstance(table, dict):
        raise SceneError(f"numerics: must be a table (got {table!r})")
    table = dict(table)
    own = {}
    for name, kind in (("dt", "float"), ("uplift", "bool"), ("fixed_block_forces", "bool"),
                       ("fixed_blocks", "str")):
        if name in table:
            own[name] = _convert(table.pop(name), kind, f"numerics.{name}")
    defaults = {f.name: f.default for f in fields(fluid.Settings)}
    settings = {}
    for name, value in table.items():
        if name not in NUMERIC_KEYS:
            raise SceneError(f"numerics.{name}: unknown key (known: dt, uplift, "
                             f"fixed_block_forces, fixed_blocks, {', '.join(NUMERIC_KEYS)})")
        default = defaults[name]
        if isinstance(default, bool):
            settings[name] = _convert(value, "bool", f"numerics.{name}")
        elif isinstance(default, int):
            settings[name] = _convert(value, "int", f"numerics.{name}")
        elif isinstance(default, str):
            settings[name] = _convert(value, "str", f"numerics.{name}")
        elif value is not None:
            settings[name] = _convert(value, "float", f"numerics.{name}")
    return Numerics(fluid=settings, **own)


TABLES = ("scene", "numerics", "fluid", "channel", "water", "inflow", "block", "friction",
          "rigid", "output")


def parse_scene(data: dict, source: str = "") -> Scene:
    """A Scene from parsed TOML: tables, keys and types checked, the whole
    scene not yet (:func:`cosim.scene.validate`)."""
    for name in data:
        if name not in TABLES:
            raise SceneError(f"{name}: unknown table (known: {', '.join(TABLES)})")

    def array(name, cls):
        items = data.get(name, [])
        if not isinstance(items, list):
            raise SceneError(f"{name}: must be an array of tables ([[{name}]])")
        return tuple(_section(cls, item, f"{name}[{k}]") for k, item in enumerate(items))

    scene = Scene(
        info=_section(SceneInfo, data.get("scene", {}), "scene"),
        numerics=_numerics(data.get("numerics", {})),
        fluid=_section(FluidProps, data.get("fluid", {}), "fluid"),
        channel=_section(Channel, data.get("channel", {}), "channel"),
        water=array("water", Water),
        inflow=(_section(InflowSpec, data["inflow"], "inflow") if "inflow" in data else None),
        block=array("block", Block),
        friction=array("friction", Friction),
        rigid=_section(RigidSpec, data.get("rigid", {}), "rigid"),
        output=_section(OutputSpec, data.get("output", {}), "output"),
        source=source,
    )
    return scene


def read_scene_file(path) -> tuple[dict, str]:
    """(parsed TOML, its text) of a scene file; SceneError naming the file."""
    try:
        text = pathlib.Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not a scene file (not UTF-8 text)") from None
    except OSError as err:
        raise SceneError(f"{path}: cannot read the scene file ({err.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: not valid TOML: {err}") from None
    return data, text



def assign(data: dict, assignments: list[str]) -> dict:
    """Apply ``table.key=value`` overrides (TOML values; ``block.NAME.key`` for a
    block, ``water.K.key`` for a water box, ``*`` for all of them) to
    TOML-shaped scene data, in place; returns it."""
    for item in assignments:
        if "=" not in item:
            raise SceneError(f"--set {item!r}: expected key=value")
        path, text = item.split("=", 1)
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text
        parts = path.strip().split(".")
        target = data
        if parts[0] in ("block", "water", "friction") and len(parts) == 3:
            items = data.get(parts[0], [])
            match = [t for k, t in enumerate(items)
                     if parts[1] in ("*", str(k), t.get("name"))]
            if not match:
                raise SceneError(f"--set {path}: no {parts[0]} '{parts[1]}'")
            for item in match[1:]:
                item[parts[2]] = value
            target, parts = match[0], parts[2:]
        elif len(parts) == 2:
            target = data.setdefault(parts[0], {})
            parts = parts[1:]
        else:
            raise SceneError(f"--set {path}: expected table.key")
        target[parts[0]] = value
    return data


def to_dict(scene: Scene) -> dict:
    """The scene as TOML-shaped data (what ``scene_from_dict`` reads)."""
    out = {}
    for f in fields(scene):
        if f.name == "source":
            continue
        value = getattr(scene, f.name)
        table = "scene" if f.name == "info" else f.name
        if value is None:
            continue
        if f.name == "numerics":
            out[table] = {"dt": value.dt, "uplift": value.uplift,
                          "fixed_block_forces": value.fixed_block_forces,
                          "fixed_blocks": value.fixed_blocks, **value.fluid}
        elif isinstance(value, tuple):
            out[table] = [dataclasses.asdict(v) for v in value]
        else:
            out[table] = dataclasses.asdict(value)
    for table in out.values():
        for item in (table if isinstance(table, list) else [table]):
            for k, v in list(item.items()):
                if isinstance(v, tuple):
                    item[k] = list(v)
    return out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def to_toml(scene: Scene) -> str:
    """The scene, every setting resolved, as TOML text that :func:`cosim.load_scene` reads."""
    lines = []
    for name, table in to_dict(scene).items():
        for item in (table if isinstance(table, list) else [table]):
            lines.append(f"[[{name}]]" if isinstance(table, list) else f"[{name}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in item.items() if v is not None]
            lines.append("")
    return "\n".join(lines)


def scene_hash(scene: Scene) -> str:
    """SHA-256 (hex) of the resolved scene: equal scenes, equal hashes."""
    return hashlib.sha256(to_toml(scene).encode()).hexdigest()


def _flat(data: dict) -> dict:
    """``--set``-style keys (``numerics.spacing``, ``block.b0.density``,
    ``water.1.max``) → values, over TOML-shaped scene data."""
    out = {}
    for table, value in data.items():
        if isinstance(value, list):
            for k, item in enumerate(value):
                label = item.get("name", k) if table == "block" else k
                out.update({f"{table}.{label}.{key}": v for key, v in item.items()})
            out[f"{table}.count"] = len(value)
        else:
            out.update({f"{table}.{key}": v for key, v in value.items()})
    return out


def changed_keys(a: Scene, b: Scene) -> list[str]:
    """The ``--set``-style keys whose values differ between two scenes (a table
    present in one only counts as its keys)."""
    fa, fb = _flat(to_dict(a)), _flat(to_dict(b))
    return sorted(k for k in fa.keys() | fb.keys() if fa.get(k) != fb.get(k))
