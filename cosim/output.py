"""HDF5 output of a run, and the reader users open it with.

Layout (one file per run):
    /                 attrs: version, scene (resolved TOML), scene_source (as given),
                      fluid_settings (JSON, every fluid.Settings value), complete
    /frames/NNNNNN    attrs: time; datasets position, velocity (N, 3), pressure (N,),
                      kind (N,) int8, body_id (N,) int32, tag (N,) int64 — gzip
    /bodies/NAME      datasets time (S,), position, velocity, angular_velocity,
                      force, torque (S, 3), orientation (S, 4) — one row per step
    /contacts         datasets time (S,), offset (S + 1,) into the per-contact
                      datasets body_a, body_b (names), point, normal,
                      friction_force (M, 3), normal_force, slip_speed (M,)
Every frame and step is flushed as it is written, so a killed run keeps them.
An XDMF file beside it (same name, ``.xdmf``), rewritten at every frame, lets
ParaView open the frames as a time series of point clouds.
"""

from __future__ import annotations

from dataclasses import dataclass

import dataclasses
import json
import os
from xml.sax.saxutils import quoteattr

import h5py
import numpy as np

from . import __version__
from .scene import Scene, scene_from_dict, to_toml, tomllib
from .simulation import BlockRecord

VECTORS = ("position", "velocity", "angular_velocity", "force", "torque")
FRAME_FIELDS = ("position", "velocity", "pressure", "kind", "body_id", "tag")
#: per-contact datasets: (name, shape of one row, dtype); the rigid.Contact fields
CONTACT_FIELDS = (("body_a", (), h5py.string_dtype()), ("body_b", (), h5py.string_dtype()),
                  ("point", (3,), "f8"), ("normal", (3,), "f8"),
                  ("friction_force", (3,), "f8"), ("normal_force", (), "f8"),
                  ("slip_speed", (), "f8"))


def _append(group, name, row):
    data = group[name]
    data.resize(data.shape[0] + 1, axis=0)
    data[-1] = row


class RunWriter:
    """Writes a run as it goes (frames, per-step bodies and contacts).

    ``resume_at`` (s) reopens an existing file instead, dropping what was
    written after that time (the steps after the checkpoint a run resumes from).
    """

    def __init__(self, path, scene: Scene, body_names: list[str],
                 resume_at: float | None = None):
        self.path = str(path)
        if resume_at is not None:
            self._reopen(resume_at)
            return
        self.file = h5py.File(self.path, "w")
        self.file.attrs["version"] = __version__
        self.file.attrs["scene"] = to_toml(scene)
        self.file.attrs["scene_source"] = scene.source
        self.file.attrs["fluid_settings"] = json.dumps(dataclasses.asdict(scene.fluid_settings()))
        self.file.attrs["complete"] = False
        self.frames = self.file.create_group("frames")
        self._xdmf: list[tuple[str, float, int]] = []
        self.bodies = self.file.create_group("bodies")
        for name in body_names:
            g = self.bodies.create_group(name)
            g.create_dataset("time", (0,), maxshape=(None,), chunks=(1024,), dtype="f8")
            g.create_dataset("orientation", (0, 4), maxshape=(None, 4), chunks=(1024, 4),
                             dtype="f8")
            for v in VECTORS:
                g.create_dataset(v, (0, 3), maxshape=(None, 3), chunks=(1024, 3), dtype="f8")
        c = self.file.create_group("contacts")
        c.create_dataset("time", (0,), maxshape=(None,), chunks=(1024,), dtype="f8")
        c.create_dataset("offset", data=np.zeros(1, dtype=np.int64), maxshape=(None,),
                         chunks=(1024,))
        for name, shape, dtype in CONTACT_FIELDS:
            c.create_dataset(name, (0, *shape), maxshape=(None, *shape), dtype=dtype,
                             chunks=(1024, *shape))

    def _reopen(self, t: float) -> None:
        self.file = h5py.File(self.path, "a")
        self.file.attrs["complete"] = False
        self.frames = self.file["frames"]
        self.bodies = self.file["bodies"]
        eps = 1e-9
        for key in list(self.frames):
            if self.frames[key].attrs["time"] > t + eps:
                del self.frames[key]
        for g in self.bodies.values():
            keep = int(np.count_nonzero(g["time"][()] <= t + eps))
            for name in g:
                g[name].resize(keep, axis=0)
        c = self.file["contacts"]
        steps = int(np.count_nonzero(c["time"][()] <= t + eps))
        c["time"].resize(steps, axis=0)
        c["offset"].resize(steps + 1, axis=0)
        total = int(c["offset"][-1])
        for name, _, _ in CONTACT_FIELDS:
            c[name].resize(total, axis=0)
        self._xdmf = [(k, float(self.frames[k].attrs["time"]), self.frames[k]["kind"].shape[0])
                      for k in sorted(self.frames)]
        self.file.flush()

    def frame(self, time: float, state) -> None:
        """Write the particles at ``time`` (s), and the XDMF index of all frames."""
        key = f"{len(self._xdmf):06d}"
        g = self.frames.create_group(key)
        g.attrs["time"] = time
        for name in FRAME_FIELDS:
            g.create_dataset(name, data=getattr(state, name), compression="gzip",
                             compression_opts=4)
        self.file.flush()
        self._xdmf.append((key, time, state.size))
        write_xdmf(xdmf_path(self.path), os.path.basename(self.path), self._xdmf)

    def step(self, time: float, records: dict, contacts: list) -> None:
        """Write one step's block records and contacts."""
        for name, r in records.items():
            g = self.bodies[name]
            _append(g, "time", time)
            _append(g, "orientation", r.orientation)
            for v in VECTORS:
                _append(g, v, getattr(r, v))
        c = self.file["contacts"]
        _append(c, "time", time)
        start = c["offset"][-1]
        _append(c, "offset", start + len(contacts))
        if contacts:
            n = start + len(contacts)
            for name, _, _ in CONTACT_FIELDS:
                c[name].resize(n, axis=0)
                c[name][start:n] = [getattr(k, name) for k in contacts]
        self.file.flush()

    def close(self, complete: bool) -> None:
        """Mark the run complete (or not) and close the file."""
        if self.file:
            self.file.attrs["complete"] = complete
            self.file.close()
            self.file = None


def xdmf_path(h5_path: str) -> str:
    """The XDMF file beside a run file."""
    return os.path.splitext(h5_path)[0] + ".xdmf"


#: XDMF attribute name → (dataset, centre type, number type, precision, components)
XDMF_ATTRIBUTES = (("velocity", "Vector", "Float", 8, 3), ("pressure", "Scalar", "Float", 8, 1),
                   ("kind", "Scalar", "Char", 1, 1), ("body_id", "Scalar", "Int", 4, 1))


def write_xdmf(path: str, h5_name: str, frames: list[tuple[str, float, int]]) -> None:
    """An XDMF 3 temporal collection of Polyvertex grids over the frames in the HDF5."""
    out = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', "<Domain>",
           '<Grid Name="particles" GridType="Collection" CollectionType="Temporal">']
    for key, time, n in frames:
        ref = f"{h5_name}:/frames/{key}"
        out += [f'<Grid Name={quoteattr(key)} GridType="Uniform">',
                f'<Time Value="{time!r}"/>',
                f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}"/>',
                '<Geometry GeometryType="XYZ">',
                f'<DataItem Dimensions="{n} 3" NumberType="Float" Precision="8" '
                f'Format="HDF">{ref}/position</DataItem>', "</Geometry>"]
        for name, kind, number, precision, comps in XDMF_ATTRIBUTES:
            dims = f"{n} {comps}" if comps > 1 else f"{n}"
            out += [f'<Attribute Name="{name}" AttributeType="{kind}" Center="Node">',
                    f'<DataItem Dimensions="{dims}" NumberType="{number}" '
                    f'Precision="{precision}" Format="HDF">{ref}/{name}</DataItem>',
                    "</Attribute>"]
        out.append("</Grid>")
    out += ["</Grid>", "</Domain>", "</Xdmf>", ""]
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        fh.write("\n".join(out))
    os.replace(tmp, path)


@dataclass
class Frame:
    """The particles at one saved time."""

    time: float
    position: np.ndarray
    velocity: np.ndarray
    pressure: np.ndarray
    kind: np.ndarray
    body_id: np.ndarray
    tag: np.ndarray


@dataclass
class BodyHistory(BlockRecord):
    """Per-step history of one block (world axes): every :class:`BlockRecord` field
    with a leading step axis, and the step times ``time`` (S,)."""

    time: np.ndarray


class Run:
    """A run read back from its HDF5 file (see :func:`open_run`)."""

    def __init__(self, path):
        self.path = str(path)
        try:
            self._file = h5py.File(self.path, "r")
        except (OSError, FileNotFoundError) as err:
            raise ValueError(f"{self.path}: not a readable run file ({err})") from None
        f = self._file
        if "frames" not in f or "bodies" not in f:
            raise ValueError(f"{self.path}: not a cosim run file (no frames/bodies)")
        self.scene = scene_from_dict(tomllib.loads(f.attrs["scene"]),
                                     source=f.attrs["scene_source"])
        keys = sorted(f["frames"])
        self._frames = keys
        self.times = np.array([f["frames"][k].attrs["time"] for k in keys])
        self.body_names = list(f["bodies"])
        self.complete = bool(f.attrs["complete"])

    def _check_time(self, t, times):
        if len(times) == 0 or t < times[0] - 1e-9 or t > times[-1] + 1e-9:
            span = f"[{times[0]:.4g}, {times[-1]:.4g}] s" if len(times) else "nothing"
            raise ValueError(f"time {t} s is outside the run ({span})")

    def frame(self, t: float) -> Frame:
        """The saved frame nearest ``t`` (s)."""
        self._check_time(t, self.times)
        g = self._file["frames"][self._frames[int(np.argmin(np.abs(self.times - t)))]]
        return Frame(float(g.attrs["time"]), *(g[n][()] for n in FRAME_FIELDS))

    def body(self, name: str) -> BodyHistory:
        """The per-step history of block ``name``."""
        if name not in self.body_names:
            raise ValueError(f"no block '{name}' in this run ({', '.join(self.body_names)})")
        g = self._file["bodies"][name]
        return BodyHistory(**{f.name: g[f.name][()] for f in dataclasses.fields(BodyHistory)})

    def contacts(self, t: float) -> list:
        """The contacts at the step nearest ``t`` (s)."""
        import rigid
        c = self._file["contacts"]
        times = c["time"][()]
        self._check_time(t, times)
        k = int(np.argmin(np.abs(times - t)))
        a, b = c["offset"][k], c["offset"][k + 1]
        return [rigid.Contact(_text(c["body_a"][i]), _text(c["body_b"][i]), c["point"][i],
                              c["normal"][i], float(c["normal_force"][i]),
                              c["friction_force"][i], float(c["slip_speed"][i]))
                for i in range(a, b)]

    def close(self) -> None:
        self._file.close()


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def open_run(path) -> Run:
    """Open a run file for reading: frames, bodies and contacts by time."""
    return Run(path)
