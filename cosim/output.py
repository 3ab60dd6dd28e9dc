"""HDF5 output of a run, and the reader users open it with.

Layout (one file per run)::

    /                 attrs: version, scene (resolved TOML), scene_source (as given),
                      fluid_settings (JSON, every fluid.Settings value), complete,
                      run_id (random, the run's identity), scene_hash (of the scene)
    /frames/NNNNNN    attrs: time; datasets position, velocity (N, 3), pressure (N,),
                      kind (N,) int8, body_id (N,) int32, tag (N,) int64 — gzip
    /frames/NNNNNN/blocks/NAME   datasets corners (8, 3): the block's box at its
                      pose (hexahedron order), force (1, 3): its fluid force (N)
    /bodies/NAME      datasets time (S,), position, velocity, angular_velocity,
                      force, torque (S, 3), orientation (S, 4), tipping (S, 4),
                      lift_off (S,) — one row per step (margins: cosim.margins)
    /contacts         datasets time (S,), offset (S + 1,) into the per-contact
                      datasets body_a, body_b (names), point, normal,
                      friction_force (M, 3), normal_force, slip_speed,
                      utilisation (M,), slipping (M,) i1

Every frame and step is flushed as it is written, so a killed run keeps them.
An XDMF file beside it (the whole name with ``.xdmf``), rewritten at every
frame, lets ParaView open the frames as a time series: the particles as a
point cloud, and each block as a hexahedron named after it, with its force.
"""

from __future__ import annotations

from dataclasses import dataclass

import contextlib
import dataclasses
import errno
import fcntl
import functools
import json
import math
import os
import re
import shutil
from time import monotonic as clock
from xml.sax.saxutils import quoteattr

import h5py
import numpy as np

from rigid import SLIP_SPEED

from . import __version__
from .scene import scene_from_dict
from .schema import Scene, to_toml, tomllib
from .simulation import BlockRecord

#: the longest body name a run file stores (fixed-length strings, kept inside
#: their dataset: HDF5's global heap of variable-length strings does not
#: survive a writer killed half-way)
NAME_BYTES = 64


@dataclass(frozen=True)
class Field:
    """One dataset of a run file, per particle, per step or per contact.

    Attributes:
        name: the dataset (and the attribute of what it is written from).
        shape: the shape of one row.
        dtype: its NumPy dtype.
        unit: its unit, for docs/reference/run-file.md ("" when it has none).
        xdmf: the XDMF attribute type ParaView shows a frame field as
            ("Vector" or "Scalar"), None when it is not shown (or is the geometry).
        since: None for a field every run file has; otherwise the field came
            later, and a file without it reads as NaN.
    """

    name: str
    shape: tuple
    dtype: str
    unit: str = ""
    xdmf: str | None = None
    since: str | None = None

    def empty(self, rows: int) -> np.ndarray:
        """What a file written before the field existed reads as: NaN, ``rows`` rows."""
        return np.full((rows, *self.shape), np.nan)


#: the particles of a frame (/frames/NNNNNN), in the order of :class:`Frame`
FRAME_FIELDS = (Field("position", (3,), "f8", "m"),
                Field("velocity", (3,), "f8", "m/s", xdmf="Vector"),
                Field("pressure", (), "f8", "Pa", xdmf="Scalar"),
                Field("kind", (), "i1", xdmf="Scalar"),
                Field("body_id", (), "i4", xdmf="Scalar"),
                Field("tag", (), "i8"))
#: one row per step of each block (/bodies/NAME): the step time, then the
#: :class:`cosim.simulation.BlockRecord` fields
BODY_FIELDS = (Field("time", (), "f8", "s"),
               Field("position", (3,), "f8", "m"),
               Field("orientation", (4,), "f8", "quaternion x, y, z, w"),
               Field("velocity", (3,), "f8", "m/s"),
               Field("angular_velocity", (3,), "f8", "rad/s"),
               Field("force", (3,), "f8", "N (N/m in 2D)"),
               Field("torque", (3,), "f8", "N m (N in 2D)"),
               Field("tipping", (4,), "f8", "margin about x+, x−, y+, y−", since="margins"),
               Field("lift_off", (), "f8", "margin", since="margins"))
#: one row per contact of each step (/contacts), the :class:`rigid.Contact`
#: fields, then what the step adds to them
CONTACT_FIELDS = (Field("body_a", (), f"S{NAME_BYTES}"), Field("body_b", (), f"S{NAME_BYTES}"),
                  Field("point", (3,), "f8", "m"), Field("normal", (3,), "f8"),
                  Field("friction_force", (3,), "f8", "N, on body A"),
                  Field("normal_force", (), "f8", "N"),
                  Field("slip_speed", (), "f8", "m/s"))
#: per-contact margins: ``|F_t| / (μs N)``, and whether the pair slips
CONTACT_MARGINS = (Field("utilisation", (), "f8", "|F_t| / (μs N)", since="margins"),
                   Field("slipping", (), "i1", since="margins"))


#: the run file attribute with the SHA-256 of every checkpoint it accepts (a
#: JSON list: the last one, and the next while it replaces the last;
#: cosim.checkpoint)
CHECKPOINT_HASHES = "checkpoint_sha256"

#: a writer keeps the per-step rows in memory and writes them together once
#: this many steps are pending or this much wall time (s) has passed since
#: the last write, and always before a frame, a checkpoint's acceptance and
#: the close: HDF5 rewrites a dataset's whole chunk at each flush, which per
#: step cost more than a small step itself (docs/results/performance.md)
PENDING_STEPS = 64
PENDING_SECONDS = 5.0
#: bytes kept free beyond what a write needs (HDF5's metadata, chunk allocation)
SPACE_MARGIN = 256 * 1024
#: bytes per particle of a frame before compression (FRAME_FIELDS)
FRAME_BYTES_PER_PARTICLE = sum(np.dtype(f.dtype).itemsize * math.prod(f.shape)
                               for f in FRAME_FIELDS)


def _as_os_error(method):
    """Report HDF5's write failures (raised by h5py as RuntimeError, the errno in
    the text) as OSError, as every other file-system error is."""
    @functools.wraps(method)
    def wrapped(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except RuntimeError as err:
            found = re.search(r"errno = (\d+)", str(err))
            code = int(found.group(1)) if found else errno.EIO
            raise OSError(code, os.strerror(code), self.path) from err
    return wrapped


def lock_path(h5_path: str) -> str:
    """The run's lock file beside its run file (cosim.run holds it for the
    whole run, and the writer and readers take turns on it per write)."""
    return f"{h5_path}.lock"


@contextlib.contextmanager
def _turn(h5_path: str, exclusive: bool):
    """Hold the run's read/write turn: a POSIX record lock on the lock file
    (independent of the run's own ``flock`` on it), exclusive for a write and
    its flush, shared for a read. Nothing to take when there is no lock file
    (no run is writing). A kill releases it with the process."""
    try:
        fd = os.open(lock_path(h5_path), os.O_RDWR if exclusive else os.O_RDONLY)
    except FileNotFoundError:
        yield
        return
    try:
        fcntl.lockf(fd, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        yield
    finally:
        os.close(fd)


def _extend(data, rows) -> None:
    """Append ``rows`` (leading axis) to a resizable dataset."""
    n = data.shape[0]
    data.resize(n + len(rows), axis=0)
    data[n:] = rows


def _resizable(group, field: Field) -> None:
    """An empty dataset of ``field`` in ``group`` that grows a row at a time."""
    group.create_dataset(field.name, (0, *field.shape), maxshape=(None, *field.shape),
                         chunks=(1024, *field.shape), dtype=field.dtype)


def _new_file(path: str, body_names: list[str]) -> h5py.File:
    """An empty run file: the frames group and the per-step tables."""
    f = h5py.File(path, "w", locking=False)
    f.attrs["version"] = __version__
    f.create_group("frames")
    bodies = f.create_group("bodies")
    for name in body_names:
        g = bodies.create_group(name)
        for field in BODY_FIELDS:
            _resizable(g, field)
    c = f.create_group("contacts")
    _resizable(c, Field("time", (), "f8"))
    c.create_dataset("offset", data=np.zeros(1, dtype=np.int64), maxshape=(None,),
                     chunks=(1024,))
    for field in CONTACT_FIELDS + CONTACT_MARGINS:
        _resizable(c, field)
    return f


def _writing(method):
    """Run a writer's method in the run's exclusive turn, so that a reader
    never sees a write half done (:func:`_turn`)."""
    @functools.wraps(method)
    def wrapped(self, *args, **kwargs):
        with _turn(self.path, exclusive=True):
            return method(self, *args, **kwargs)
    return wrapped


class RunWriter:
    """Writes a run as it goes (frames, per-step bodies and contacts).

    ``resume_at`` (s) continues an existing file instead: what it holds up to
    that time (the checkpoint a run resumes from) is copied into a fresh file
    that then replaces it, so that whatever a killed writer left half-written
    after the checkpoint is never read or built on.
    """

    def __init__(self, path, scene: Scene, body_names: list[str], identity: dict,
                 resume_at: float | None = None):
        self.path = str(path)
        self.body_names = list(body_names)
        self._xdmf: list[XdmfFrame] = []
        #: steps not yet written: (time, records, contacts, utilisation) each
        self._pending: list[tuple] = []
        self._written_at = clock()
        self._start(scene, identity, resume_at)

    @_as_os_error
    @_writing
    def _start(self, scene: Scene, identity: dict, resume_at: float | None) -> None:
        """Make the file (or rebuild it up to ``resume_at``) and describe the run."""
        if resume_at is not None:
            self._rebuild(resume_at)
        else:
            self.file = _new_file(self.path, self.body_names)
        #: the SHA-256 of the checkpoints the file accepts
        self.checkpoints = _accepted_checkpoints(self.file)
        self._describe(scene, identity)

    def _describe(self, scene: Scene, identity: dict) -> None:
        """The scene and the run's identity in the file's attributes (a resumed
        run that extends the end time writes its new scene)."""
        a = self.file.attrs
        a["scene"] = to_toml(scene)
        a["scene_source"] = scene.source
        a["fluid_settings"] = json.dumps(dataclasses.asdict(scene.settings))
        a["run_id"], a["scene_hash"] = identity["run_id"], identity["scene_hash"]
        a["complete"] = False
        self.file.flush()

    def _rebuild(self, t: float) -> None:
        """Copy the frames, steps and contacts up to ``t`` (s) into a new file,
        which replaces the old one."""
        tmp = f"{self.path}.resume.tmp"
        try:
            with h5py.File(self.path, "r", locking=False) as old, \
                    _new_file(tmp, self.body_names) as new:
                self._copy_until(old, new, t + 1e-9)
            os.replace(tmp, self.path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.remove(tmp)
            raise
        self.file = h5py.File(self.path, "a", locking=False)

    def _copy_until(self, old: h5py.File, new: h5py.File, t: float) -> None:
        """Copy attributes, frames, steps and contacts up to ``t`` (s); a frame
        that cannot be read (a write cut short) is left behind."""
        for key, value in old.attrs.items():
            new.attrs[key] = value
        for key in sorted(old["frames"]):
            try:
                time = float(old["frames"][key].attrs["time"])
            except (KeyError, OSError, RuntimeError):
                continue
            if time <= t:
                old.copy(old["frames"][key], new["frames"], name=key)
                self._xdmf.append(XdmfFrame(key, time, old["frames"][key]["kind"].shape[0]))
        for name in self.body_names:
            g = old["bodies"][name]
            keep = int(np.count_nonzero(g["time"][()] <= t))
            for field in g:
                _extend(new["bodies"][name][field], g[field][:keep])
        c = old["contacts"]
        steps = int(np.count_nonzero(c["time"][()] <= t))
        _extend(new["contacts"]["time"], c["time"][:steps])
        _extend(new["contacts"]["offset"], c["offset"][1:steps + 1])
        total = int(c["offset"][steps])
        for field in CONTACT_FIELDS + CONTACT_MARGINS:
            _extend(new["contacts"][field.name], c[field.name][:total])

    @_as_os_error
    @_writing
    def accept_checkpoints(self, hashes: list[str]) -> None:
        """Keep ``hashes`` (SHA-256, hex) as the checkpoints this run may resume from."""
        self._write_pending()
        self.checkpoints = list(hashes)
        self.file.attrs[CHECKPOINT_HASHES] = json.dumps(self.checkpoints)
        self.file.flush()

    def reserve(self, nbytes: float) -> None:
        """Raise OSError(ENOSPC) unless the file's disk has ``nbytes`` plus a
        margin free: HDF5 is not crash-safe, and a write that fails half-way
        can leave the file unreadable, so a run stops before it."""
        free = shutil.disk_usage(os.path.dirname(os.path.abspath(self.path))).free
        if free < nbytes + SPACE_MARGIN:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), self.path)

    @_as_os_error
    @_writing
    def frame(self, time: float, state, corners: np.ndarray, force: np.ndarray) -> None:
        """Write the particles and the blocks at ``time`` (s), and the XDMF index.

        Args:
            corners: (B, 8, 3) each block's box corners (m), hexahedron order.
            force: (B, 3) each block's fluid force (N).
        """
        self._write_pending()
        key = f"{int(self._xdmf[-1].key) + 1 if self._xdmf else 0:06d}"
        g = self.file["frames"].create_group(key)
        g.attrs["time"] = time
        for field in FRAME_FIELDS:
            g.create_dataset(field.name, data=getattr(state, field.name), compression="gzip",
                             compression_opts=4)
        blocks = g.create_group("blocks")
        for name, c, f in zip(self.body_names, corners, force):
            b = blocks.create_group(name)
            b.create_dataset("corners", data=np.asarray(c, dtype=np.float64))
            b.create_dataset("force", data=np.asarray(f, dtype=np.float64).reshape(1, 3))
        self.file.flush()
        self._xdmf.append(XdmfFrame(key, time, state.size))
        write_xdmf(xdmf_path(self.path), os.path.basename(self.path), self._xdmf,
                   self.body_names)

    def step(self, time: float, records: dict, contacts: list, utilisation: list) -> None:
        """Keep one step's block records and contacts, with each contact's
        friction utilisation (its slip state is its slip speed above
        rigid.SLIP_SPEED), for the next write (``PENDING_STEPS``)."""
        self._pending.append((time, records, list(contacts), list(utilisation)))
        if (len(self._pending) >= PENDING_STEPS
                or clock() - self._written_at >= PENDING_SECONDS):
            self.write_pending()

    @_as_os_error
    @_writing
    def write_pending(self) -> None:
        """Write the steps kept so far, and flush."""
        self._write_pending()

    def _write_pending(self) -> None:
        """:meth:`write_pending` inside a turn already held: each dataset
        grows once by all the pending rows."""
        self._written_at = clock()
        if not self._pending:
            return
        pending, self._pending = self._pending, []
        times = np.array([p[0] for p in pending])
        for name in self.body_names:
            g = self.file["bodies"][name]
            _extend(g["time"], times)
            for field in BODY_FIELDS[1:]:
                _extend(g[field.name], np.array([getattr(p[1][name], field.name)
                                                 for p in pending]))
        c = self.file["contacts"]
        start = int(c["offset"][-1])
        counts = np.array([len(p[2]) for p in pending], dtype=np.int64)
        _extend(c["time"], times)
        _extend(c["offset"], start + np.cumsum(counts))
        contacts = [k for p in pending for k in p[2]]
        if contacts:
            columns = {f.name: [getattr(k, f.name) for k in contacts] for f in CONTACT_FIELDS}
            columns["utilisation"] = [u for p in pending for u in p[3]]
            columns["slipping"] = [k.slip_speed > SLIP_SPEED for k in contacts]
            for field in CONTACT_FIELDS + CONTACT_MARGINS:
                values = columns[field.name]
                if field.dtype == f"S{NAME_BYTES}":
                    values = [v.encode() for v in values]
                _extend(c[field.name], np.asarray(values, dtype=field.dtype))
        self.file.flush()

    @_as_os_error
    @_writing
    def close(self, complete: bool) -> None:
        """Mark the run complete (or not) and close the file."""
        if self.file:
            self._write_pending()
            self.file.attrs["complete"] = complete
            self.file.close()
            self.file = None


def xdmf_path(h5_path: str) -> str:
    """The XDMF file beside a run file: the whole file name with ``.xdmf``."""
    return f"{h5_path}.xdmf"


@dataclass(frozen=True)
class XdmfFrame:
    """One frame of the XDMF index: its group key, time (s) and particle count."""

    key: str
    time: float
    particles: int


#: XDMF's number type of a NumPy dtype kind
XDMF_NUMBERS = {"f": "Float", "i": "Int"}


def _xdmf_number(field: Field) -> tuple[str, int]:
    """(XDMF NumberType, Precision) of a field's dtype (one-byte integers are Char)."""
    dtype = np.dtype(field.dtype)
    number = "Char" if dtype.kind == "i" and dtype.itemsize == 1 else XDMF_NUMBERS[dtype.kind]
    return number, dtype.itemsize


def _hdf_item(ref: str, dims: str, number: str = "Float", precision: int = 8) -> str:
    return (f'<DataItem Dimensions="{dims}" NumberType="{number}" Precision="{precision}" '
            f'Format="HDF">{ref}</DataItem>')


def _particle_grid(h5_name: str, frame: XdmfFrame) -> list[str]:
    ref = f"{h5_name}:/frames/{frame.key}"
    n = frame.particles
    out = [f'<Grid Name={quoteattr(frame.key)} GridType="Uniform">',
           f'<Time Value="{frame.time!r}"/>',
           f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}"/>',
           '<Geometry GeometryType="XYZ">', _hdf_item(f"{ref}/position", f"{n} 3"),
           "</Geometry>"]
    for field in FRAME_FIELDS:
        if field.xdmf is None:
            continue
        dims = " ".join(str(d) for d in (n, *field.shape))
        out += [f'<Attribute Name="{field.name}" AttributeType="{field.xdmf}" Center="Node">',
                _hdf_item(f"{ref}/{field.name}", dims, *_xdmf_number(field)), "</Attribute>"]
    return out + ["</Grid>"]


def _block_grids(h5_name: str, frame: XdmfFrame, names: list[str]) -> list[str]:
    """One hexahedron per block, named after it, with its force and body id."""
    ref = f"{h5_name}:/frames/{frame.key}/blocks"
    out = [f'<Grid Name={quoteattr(frame.key)} GridType="Collection" '
           'CollectionType="Spatial">', f'<Time Value="{frame.time!r}"/>']
    for k, name in enumerate(names):
        out += [f'<Grid Name={quoteattr(name)} GridType="Uniform">',
                '<Topology TopologyType="Hexahedron" NumberOfElements="1">',
                '<DataItem Dimensions="1 8" NumberType="Int" Format="XML">0 1 2 3 4 5 6 7'
                '</DataItem>', '</Topology>',
                '<Geometry GeometryType="XYZ">', _hdf_item(f"{ref}/{name}/corners", "8 3"),
                '</Geometry>',
                '<Attribute Name="force" AttributeType="Vector" Center="Cell">',
                _hdf_item(f"{ref}/{name}/force", "1 3"), '</Attribute>',
                '<Attribute Name="body_id" AttributeType="Scalar" Center="Cell">',
                f'<DataItem Dimensions="1" NumberType="Int" Format="XML">{k}</DataItem>',
                '</Attribute>', "</Grid>"]
    return out + ["</Grid>"]


def write_xdmf(path: str, h5_name: str, frames: list[XdmfFrame], body_names: list[str]) -> None:
    """An XDMF 3 index over the frames in the HDF5: a temporal collection of
    Polyvertex grids (the particles) and, when the scene has blocks, one of
    spatial collections of hexahedra (the blocks)."""
    out = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', "<Domain>",
           '<Grid Name="particles" GridType="Collection" CollectionType="Temporal">']
    for frame in frames:
        out += _particle_grid(h5_name, frame)
    out.append("</Grid>")
    if body_names:
        out.append('<Grid Name="blocks" GridType="Collection" CollectionType="Temporal">')
        for frame in frames:
            out += _block_grids(h5_name, frame, body_names)
        out.append("</Grid>")
    out += ["</Domain>", "</Xdmf>", ""]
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
    """Per-step history of one block (world axes): every :class:`cosim.simulation.BlockRecord` field
    with a leading step axis, and the step times ``time`` (S,)."""

    time: np.ndarray


@contextlib.contextmanager
def _reading(path: str):
    """A run file open for one read, in the run's shared turn; ValueError naming
    it when it cannot be read.

    A run still being written is read as it stands between two of its writes:
    the writer flushes every write and holds the exclusive turn while it
    writes, and the file is opened without HDF5's own lock (which the writer
    does not take either), so that readers, ParaView included, can open it
    mid-run."""
    if os.path.isdir(path):
        raise ValueError(f"{path} is a directory, not a run file")
    with _turn(path, exclusive=False):
        try:
            f = h5py.File(path, "r", locking=False)
        except OSError as err:
            raise ValueError(f"{path}: not a readable run file ({err})") from None
        with f:
            if "frames" not in f or "bodies" not in f:
                raise ValueError(f"{path}: not a cosim run file (no frames/bodies)")
            yield f


def _accepted_checkpoints(f: h5py.File) -> list[str]:
    """The SHA-256 of the checkpoints a run file accepts (none in a file
    written before checkpoints had them)."""
    return json.loads(_text(f.attrs[CHECKPOINT_HASHES])) if CHECKPOINT_HASHES in f.attrs else []


def read_identity(path: str) -> dict:
    """The run id and scene hash a run file carries (None for files written before
    runs had identities), and ``checkpoints``: the SHA-256 of the checkpoints it
    accepts (empty for files written before checkpoints had them)."""
    with _reading(path) as f:
        out = {k: (_text(f.attrs[k]) if k in f.attrs else None) for k in ("run_id", "scene_hash")}
        out["checkpoints"] = _accepted_checkpoints(f)
    return out


class Run:
    """A run read back from its HDF5 file (see :func:`cosim.open_run`).

    Each read opens the file for itself and closes it, in the run's shared
    turn (``_reading``): a run still being written can be read while it
    runs. The frames are those written when the run was opened; the per-step
    histories and contacts are those written when they are asked for.
    """

    def __init__(self, path):
        self.path = str(path)
        with _reading(self.path) as f:
            self.scene = scene_from_dict(tomllib.loads(f.attrs["scene"]),
                                         source=f.attrs["scene_source"])
            self._frames, times, self.damaged = [], [], []
            for key in sorted(f["frames"]):
                try:
                    times.append(float(f["frames"][key].attrs["time"]))
                    self._frames.append(key)
                except (KeyError, OSError, RuntimeError):  # a write cut short
                    self.damaged.append(key)
            self.times = np.array(times)
            self.body_names = list(f["bodies"])
            self.complete = bool(f.attrs["complete"])
            self.run_id = _text(f.attrs["run_id"]) if "run_id" in f.attrs else None

    @staticmethod
    def _nearest(t, times, what: str) -> int:
        """Index of the entry of ``times`` nearest ``t``; ValueError when ``t`` is
        not a number or lies outside them."""
        if not isinstance(t, (int, float, np.floating)) or not math.isfinite(t):
            raise ValueError(f"time {t!r}: must be a finite number of seconds")
        if len(times) == 0 or t < times[0] - 1e-9 or t > times[-1] + 1e-9:
            span = f"[{times[0]:.4g}, {times[-1]:.4g}] s" if len(times) else "nothing"
            raise ValueError(f"time {t} s is outside the run's {what} ({span})")
        return int(np.argmin(np.abs(np.asarray(times) - t)))

    def frame_time(self, t: float) -> float:
        """The time (s) of the saved frame nearest ``t``: what :meth:`frame` returns."""
        return float(self.times[self._nearest(t, self.times, "frames")])

    def reaches(self, t: float) -> bool:
        """Whether the run is finished or holds its steps up to ``t`` (s): a run
        stopped early can still answer for the times it has."""
        with _reading(self.path) as f:
            steps = f["contacts"]["time"]
            return self.complete or (len(steps) > 0 and float(steps[-1]) >= t - 1e-9)

    def step_time(self, t: float) -> float:
        """The time (s) of the step nearest ``t``: what :meth:`contacts` returns."""
        with _reading(self.path) as f:
            times = f["contacts"]["time"][()]
        return float(times[self._nearest(t, times, "steps")])

    def frame(self, t: float) -> Frame:
        """The saved frame nearest ``t`` (s)."""
        key = self._frames[self._nearest(t, self.times, "frames")]
        with _reading(self.path) as f:
            g = f["frames"][key]
            return Frame(float(g.attrs["time"]), *(g[x.name][()] for x in FRAME_FIELDS))

    def body(self, name: str) -> BodyHistory:
        """The per-step history of block ``name`` (margins NaN in a file written
        before runs recorded them)."""
        if name not in self.body_names:
            raise ValueError(f"no block '{name}' in this run ({', '.join(self.body_names)})")
        with _reading(self.path) as f:
            g = f["bodies"][name]
            return BodyHistory(**{x.name: _read(g, x, g["time"].shape[0]) for x in BODY_FIELDS})

    def margins(self, t: float) -> dict:
        """{block name: (tipping (4,) about x+, x−, y+, y−, lift-off)} at the step
        nearest ``t`` (s)."""
        tipping, lift_off = (x for x in BODY_FIELDS if x.name in ("tipping", "lift_off"))
        out = {}
        with _reading(self.path) as f:
            k = self._nearest(t, f["contacts"]["time"][()], "steps")
            for name in self.body_names:
                g = f["bodies"][name]
                out[name] = (_row(g, tipping, k), float(_row(g, lift_off, k)))
        return out

    def utilisation(self, t: float) -> list[float]:
        """``|F_t| / (μs N)`` of each contact of :meth:`contacts` at the step nearest ``t``."""
        with _reading(self.path) as f:
            c = f["contacts"]
            k = self._nearest(t, c["time"][()], "steps")
            a, b = c["offset"][k], c["offset"][k + 1]
            return [float(u) for u in _read(c, _contact_field("utilisation"), b)[a:b]]

    def pairs(self) -> dict:
        """Every contact pair's history: {(body_a, body_b): PairHistory}."""
        with _reading(self.path) as f:
            c = f["contacts"]
            times, offset = c["time"][()], c["offset"][()]
            step = np.repeat(np.arange(times.size), np.diff(offset))
            a = [_text(v) for v in c["body_a"][()]]
            b = [_text(v) for v in c["body_b"][()]]
            fields = {name: c[name][()]
                      for name in ("normal_force", "friction_force", "slip_speed")}
            use = _read(c, _contact_field("utilisation"), step.size)
        rows: dict = {}
        for i, key in enumerate(zip(a, b)):
            rows.setdefault(key, []).append(i)
        return {key: PairHistory(times[step[r]], fields["normal_force"][r],
                                 fields["friction_force"][r], use[r],
                                 fields["slip_speed"][r] > SLIP_SPEED)
                for key, r in rows.items()}

    def contacts(self, t: float) -> list:
        """The contacts at the step nearest ``t`` (s)."""
        import rigid
        with _reading(self.path) as f:
            c = f["contacts"]
            k = self._nearest(t, c["time"][()], "steps")
            a, b = c["offset"][k], c["offset"][k + 1]
            return [rigid.Contact(_text(c["body_a"][i]), _text(c["body_b"][i]), c["point"][i],
                                  c["normal"][i], float(c["normal_force"][i]),
                                  c["friction_force"][i], float(c["slip_speed"][i]))
                    for i in range(a, b)]

    def close(self) -> None:
        """Nothing is held open between reads: kept so that ``contextlib.closing``
        and code written for files held open still work."""


@dataclass
class PairHistory:
    """One contact pair over the steps it touched: time (K,), normal_force (K,),
    friction_force (K, 3) on body A, utilisation ``|F_t| / (μs N)`` (K,), slipping (K,)."""

    time: np.ndarray
    normal_force: np.ndarray
    friction_force: np.ndarray
    utilisation: np.ndarray
    slipping: np.ndarray


def _read(group, field: Field, rows: int) -> np.ndarray:
    """The dataset of ``field`` in ``group``; NaN (``rows`` rows) in a file
    written before the field existed."""
    if field.name in group:
        return group[field.name][()]
    if field.since is None:
        raise KeyError(f"{group.name}/{field.name}: missing from the run file")
    return field.empty(rows)


def _row(group, field: Field, k: int) -> np.ndarray:
    """Row ``k`` of :func:`_read`, reading only that row."""
    return group[field.name][k] if field.name in group else field.empty(1)[0]


def _contact_field(name: str) -> Field:
    """The per-contact :class:`Field` called ``name``."""
    return next(f for f in CONTACT_FIELDS + CONTACT_MARGINS if f.name == name)


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def open_run(path) -> Run:
    """Open a run file for reading: frames, bodies and contacts by time."""
    return Run(path)
