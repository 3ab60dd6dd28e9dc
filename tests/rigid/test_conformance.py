"""One conformance suite for every rigid backend that has the feature (docs/explanation/rigid.md)."""

import math

import numpy as np
import pytest

import rigid
from rigid import BoxSpec

from .engines import ALL, backend_param, backends_with, names_with

G = 9.81
DT = 0.005
BLOCK = dict(size=(0.5, 1.5, 0.5), density=2300.0, static_friction=0.4, dynamic_friction=0.3)
MASS = 0.5 * 1.5 * 0.5 * 2300.0


def floor(backend, **kw):
    return backend.add_box(BoxSpec(size=(41, 5, 0.2), center=(20.5, 2.5, -0.1), fixed=True,
                                   name="floor", **kw))


def settle(backend, steps=20):
    for _ in range(steps):
        backend.step()


def push(backend, body, force, steps):
    """Apply a constant world force for ``steps`` steps; return the x velocities."""
    out = []
    for _ in range(steps):
        backend.apply_wrench(body, force, (0, 0, 0))
        backend.step()
        out.append(backend.velocity(body)[0].copy())
    return np.array(out)


# ------------------------------------------------------------------ free motion
@pytest.mark.parametrize("name", backends_with("free"))
def test_free_fall_and_constant_wrench_are_exact(name):
    b = rigid.make_backend(name, gravity=(0, 0, -G), dt=DT)
    body = b.add_box(BoxSpec(center=(0, 0, 100.0), **BLOCK))
    force = np.array([100.0, -50.0, 25.0])
    n = 200
    for _ in range(n):
        b.apply_wrench(body, force, (0, 0, 0))
        b.step()
    accel = force / MASS + np.array([0, 0, -G])
    v, w = b.velocity(body)
    pos, quat = b.pose(body)
    assert np.allclose(v, accel * n * DT, rtol=1e-9, atol=0)
    # semi-implicit Euler: x_n = x_0 + a Δt² n(n + 1)/2
    displacement = accel * DT * DT * n * (n + 1) / 2
    assert np.allclose(pos - [0, 0, 100.0], displacement, rtol=1e-9, atol=0)
    assert np.allclose(w, 0.0, atol=1e-12)


@pytest.mark.parametrize("name", backends_with("free"))
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_torque_about_a_principal_axis(name, axis):
    b = rigid.make_backend(name, gravity=(0, 0, 0), dt=DT)
    spec = BoxSpec(center=(0, 0, 10.0), **BLOCK)
    body = b.add_box(spec)
    torque = np.zeros(3)
    torque[axis] = 200.0
    b.apply_wrench(body, (0, 0, 0), torque)
    b.step()
    expected = torque[axis] / spec.inertia[axis] * DT
    assert b.velocity(body)[1][axis] == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("name", backends_with("free"))
def test_wrench_is_cleared_after_a_step(name):
    b = rigid.make_backend(name, gravity=(0, 0, 0), dt=DT)
    body = b.add_box(BoxSpec(center=(0, 0, 10.0), **BLOCK))
    b.apply_wrench(body, (MASS, 0, 0), (0, 0, 0))
    b.step()
    b.step()
    assert b.velocity(body)[0][0] == pytest.approx(DT, rel=1e-9)


# -------------------------------------------------------------------- friction
def block_on_floor(name):
    b = rigid.make_backend(name, dt=DT)
    floor(b)
    body = b.add_box(BoxSpec(center=(10.25, 2.45, 0.25), name="b0", **BLOCK))
    settle(b)
    return b, body


def block_on_block(name):
    """A block on a 6 m long base block (room to slide) on the floor."""
    b = rigid.make_backend(name, dt=DT)
    floor(b)
    base = dict(BLOCK, size=(6.0, 1.5, 0.5))
    b.add_box(BoxSpec(center=(10.25, 2.45, 0.25), name="base", **base))
    top = b.add_box(BoxSpec(center=(10.25, 2.45, 0.75), name="top", **BLOCK))
    settle(b)
    return b, top


def block_against_wall(name):
    """No gravity; the block's 1.5 × 0.5 m face is pressed onto a wall (normal +x)
    with W, and the pushes run along y.

    End-on (its 1.5 m axis along the normal) the block would topple instead of
    sliding, in Bullet as in reality: 0.396 W × 0.75 m > W × 0.25 m."""
    b = rigid.make_backend(name, gravity=(0, 0, 0), dt=DT)
    b.add_box(BoxSpec(size=(0.2, 41, 2.0), center=(-0.1, 20.5, 1.0), fixed=True, name="wall"))
    body = b.add_box(BoxSpec(center=(0.25, 10.0, 1.0), name="b0", **BLOCK))
    for _ in range(20):
        b.apply_wrench(body, (-MASS * G, 0, 0), (0, 0, 0))
        b.step()
    return b, body


def cube_against_side_wall(name):
    """No gravity; a 0.5 m cube pressed with its weight onto a channel side wall
    (normal +y), pushed along the channel (x)."""
    b = rigid.make_backend(name, gravity=(0, 0, 0), dt=DT)
    b.add_box(BoxSpec(size=(41, 0.2, 2.0), center=(20.5, -0.1, 1.0), fixed=True, name="wall"))
    body = b.add_box(BoxSpec(center=(10.25, 0.25, 1.0), name="b0",
                             **dict(BLOCK, size=(0.5, 0.5, 0.5), mass=MASS)))
    for _ in range(20):
        b.apply_wrench(body, (0, -MASS * G, 0), (0, 0, 0))
        b.step()
    return b, body


SCENES = [("floor", block_on_floor, (0, 0, 0), 0), ("contact", block_on_block, (0, 0, 0), 0),
          ("contact", block_against_wall, (-MASS * G, 0, 0), 1),
          ("contact", cube_against_side_wall, (0, -MASS * G, 0), 0)]
FRICTION_CASES = [backend_param(name, make, press, axis, id=f"{name}-{make.__name__}")
                  for feature, make, press, axis in SCENES for name in names_with(feature)]


def along(axis, value):
    out = np.zeros(3)
    out[axis] = value
    return out


@pytest.mark.parametrize("name,make,press,axis", FRICTION_CASES)
def test_static_friction_holds_below_mu_s(name, make, press, axis):
    b, body = make(name)
    x0 = b.pose(body)[0]
    push(b, body, np.add(press, along(axis, 0.99 * 0.4 * MASS * G)), 400)
    assert abs(b.pose(body)[0][axis] - x0[axis]) < 1e-5


@pytest.mark.parametrize("name,make,press,axis", FRICTION_CASES)
def test_kinetic_friction_when_sliding(name, make, press, axis):
    b, body = make(name)
    v = push(b, body, np.add(press, along(axis, 1.01 * 0.4 * MASS * G)), 400)
    assert v[-1][axis] > 1.0
    accel = (v[-1][axis] - v[99][axis]) / (300 * DT)
    assert accel == pytest.approx((1.01 * 0.4 - 0.3) * G, rel=0.01)
    assert_reports_kinetic_friction(b, body, np.add(press, along(axis, 1.01 * 0.4 * MASS * G)),
                                    0.3)


def assert_reports_kinetic_friction(backend, body, force, mu_d, steps=40):
    """A sliding pair's contacts report the friction it felt: μd N, summed over
    ``steps`` more steps of ``force`` (a pair whose normal force chatters from
    step to step gets its μs − μd correction from the step before)."""
    friction = normal = 0.0
    for _ in range(steps):
        backend.apply_wrench(body, force, (0, 0, 0))
        backend.step()
        (c,) = [c for c in backend.contacts() if c.slip_speed > rigid.SLIP_SPEED]
        friction += np.linalg.norm(c.friction_force)
        normal += c.normal_force
    assert friction == pytest.approx(mu_d * normal, rel=0.01)


@pytest.mark.parametrize("name,make,press,axis", FRICTION_CASES)
def test_sliding_block_stops_at_the_coulomb_distance(name, make, press, axis):
    b, body = make(name)
    x0 = b.pose(body)[0][axis]
    b.set_velocity(body, along(axis, 2.0), (0, 0, 0))
    for _ in range(1000):
        b.apply_wrench(body, press, (0, 0, 0))
        b.step()
        if b.velocity(body)[0][axis] < 1e-6:
            break
    assert b.pose(body)[0][axis] - x0 == pytest.approx(2.0 ** 2 / (2 * 0.3 * G), rel=0.01)


def coulomb_turn(v0, w0, mu_d, size, dt=1e-4):
    """Degrees a box sliding at ``v0`` (m/s, along x) and spinning at ``w0``
    (rad/s) on its four bottom corners, each carrying a quarter of its weight,
    turns before it stops, under Coulomb friction μd at each corner (explicit
    Euler at ``dt``; 1e-4 s is within 0.01 % of 2e-5 s)."""
    a, b = size[0], size[1]
    rho2 = (a * a + b * b) / 12.0
    corners = [(sx * a / 2, sy * b / 2) for sx in (-1, 1) for sy in (-1, 1)]
    v, w, turned = np.array([v0, 0.0]), w0, 0.0
    while np.hypot(*v) > 1e-3 or abs(w) > 1e-3:
        force, moment = np.zeros(2), 0.0
        for x, y in corners:
            slip = np.array([v[0] - w * y, v[1] + w * x])
            f = -mu_d * G / 4 * slip / np.linalg.norm(slip)
            force += f
            moment += x * f[1] - y * f[0]
        v, w = v + dt * force, w + dt * moment / rho2
        turned += dt * w
    return math.degrees(turned)


TURN_CASES = [backend_param(name, marks=(pytest.mark.xfail(
    strict=True, reason="Bullet resists the slip across a sliding block's path too "
                        "strongly (μs at each corner, the μs − μd correction at the centroid, "
                        "a pyramid clamping each tangent apart): it turns far less than "
                        "Coulomb's angle (docs/results/engines.md)") if name == "pybullet"
    else ())) for name in names_with("contact")]


@pytest.mark.parametrize("name", TURN_CASES)
def test_a_sliding_spinning_block_turns_the_coulomb_angle(name):
    """Sliding at 2 m/s and spinning at 1 rad/s, the block's friction resists
    its turning only through the slip across its path at each corner: it turns
    26.0° while it stops (the yaw of Case 3's blocks, F3, rests on this)."""
    b, body = block_on_floor(name)
    b.set_velocity(body, (2.0, 0, 0), (0, 0, 1.0))
    for _ in range(1000):
        b.step()
        v, w = b.velocity(body)
        if np.linalg.norm(v) < 1e-4 and abs(w[2]) < 1e-4:
            break
    q = b.pose(body)[1]
    turned = math.degrees(2 * math.atan2(q[2], q[3]))
    assert turned == pytest.approx(coulomb_turn(2.0, 1.0, 0.3, BLOCK["size"]), rel=0.02)


#: the onset push, in W through the centre: Coulomb's acceleration from the
#: first step is (0.5 − μd) g
ONSET_PUSH = 0.5


def onset_errors(backend, body, press, axis, steps):
    """Pushed with ONSET_PUSH W from rest: (v − a n dt) / (a dt) after each of
    ``steps`` steps, the velocity's error in steps' worth of Coulomb's."""
    force = np.add(press, along(axis, ONSET_PUSH * MASS * G))
    v = push(backend, body, force, max(steps))[:, axis]
    a = (ONSET_PUSH - 0.3) * G
    return [(v[n - 1] - a * n * DT) / (a * DT) for n in steps]


@pytest.mark.parametrize("name,make,press,axis", FRICTION_CASES)
def test_sliding_starts_from_rest_as_coulomb_says(name, make, press, axis):
    """Within one step's worth (a dt) of Coulomb's velocity after 10, 60 and
    100 steps: the onset itself, not only the sliding once it has begun."""
    b, body = make(name)
    errors = onset_errors(b, body, press, axis, [10, 60, 100])
    assert max(abs(e) for e in errors) <= 1.0, errors


# ------------------------------------------- Case 4's interface: a same-size base
#: block–block (μs, μd): the Cases' 0.4 / 0.3, and the sensitivity runs' lowest
#: (docs/results/f4.md) given to the interface alone, the floor kept at 0.4 / 0.3
INTERFACES = [(0.4, 0.3), (0.16, 0.12)]


def upper_on_same_size_base(name, interface, dt=DT):
    """Case 4's geometry: an upper block on a base of its own size, on the floor;
    the interface's friction set for that pair alone."""
    b = rigid.make_backend(name, dt=dt)
    floor(b)
    base = b.add_box(BoxSpec(center=(10.25, 2.45, 0.25), name="base", **BLOCK))
    top = b.add_box(BoxSpec(center=(10.25, 2.45, 0.75), name="top", **BLOCK))
    b.set_pair_friction([(base, top, *interface)])
    settle(b)
    return b, base, top


@pytest.mark.parametrize("name", backends_with("contact"))
@pytest.mark.parametrize("interface", INTERFACES, ids=str)
def test_friction_onset_on_a_same_size_base(name, interface):
    mu_s, _ = interface
    b, base, top = upper_on_same_size_base(name, interface)
    x0 = b.pose(top)[0]
    push(b, top, (0.99 * mu_s * MASS * G, 0, 0), 400)
    assert abs(b.pose(top)[0][0] - x0[0]) < 1e-5
    assert abs(b.pose(base)[0][0] - 10.25) < 1e-5


@pytest.mark.parametrize("name", backends_with("contact"))
def test_sliding_starts_from_rest_on_a_same_size_base(name):
    """As on the floor, after 10 and 60 steps (0.088 m slid). By 100 steps the
    block has slid 0.245 m, past the 0.175 m ahead at which the push tips it
    about the base's front edge (:func:`test_sliding_on_a_same_size_base`):
    no longer a question of friction."""
    b, base, top = upper_on_same_size_base(name, (0.4, 0.3))
    errors = onset_errors(b, top, (0, 0, 0), 0, [10, 60])
    assert max(abs(e) for e in errors) <= 1.0, errors


@pytest.mark.parametrize("name", backends_with("contact"))
@pytest.mark.parametrize("interface", INTERFACES, ids=str)
def test_sliding_on_a_same_size_base(name, interface):
    """Over 0.5 s the block slides 0.05–0.13 m, short of the 0.25 − 0.25 μd m
    ahead at which the push through its centre, less its inertia, tips it
    about the base's front edge (both engines tip it there: 0.179 m at 0.4 / 0.3)."""
    mu_s, mu_d = interface
    b, base, top = upper_on_same_size_base(name, interface)
    v = push(b, top, (1.01 * mu_s * MASS * G, 0, 0), 80)
    accel = (v[-1][0] - v[39][0]) / (40 * DT)
    assert accel == pytest.approx((1.01 * mu_s - mu_d) * G, rel=0.01)
    assert abs(b.pose(base)[0][0] - 10.25) < 1e-5
    assert_reports_kinetic_friction(b, top, (1.01 * mu_s * MASS * G, 0, 0), mu_d, steps=20)
    assert b.pose(top)[0][0] - 10.25 < 0.25 - 0.25 * mu_d


@pytest.mark.parametrize("name", backends_with("contact"))
@pytest.mark.parametrize("interface", INTERFACES, ids=str)
def test_stopping_on_a_same_size_base(name, interface):
    """The time step's own error in the distance is μd g dt / 2v: 1.5 % at
    dt = 5 ms and 1 m/s, so the check runs at 1 ms."""
    _, mu_d = interface
    b, base, top = upper_on_same_size_base(name, interface, dt=0.001)
    speed = 0.5 if mu_d < 0.2 else 1.0  # stops within its base: 0.11 / 0.17 m
    b.set_velocity(top, (speed, 0, 0), (0, 0, 0))
    for _ in range(2000):
        b.step()
        if b.velocity(top)[0][0] < 1e-6:
            break
    assert b.pose(top)[0][0] - 10.25 == pytest.approx(speed ** 2 / (2 * mu_d * G), rel=0.01)


def test_pybullet_refuses_pair_friction_a_product_law_cannot_give():
    """One interface of a three-high column at 0.2, the rest 0.4: no per-body
    values do it; every block pair at 0.2 they do."""
    b = rigid.make_backend("pybullet", dt=DT)
    floor(b)
    boxes = [b.add_box(BoxSpec(center=(10.25, 2.45, 0.25 + 0.5 * k), name=f"b{k}", **BLOCK))
             for k in range(3)]
    b.set_pair_friction([(boxes[0], boxes[1], 0.4, 0.3)])
    with pytest.raises(rigid.SpecError, match="'b0'–'b1'|'b1'–'b2'|product"):
        b.set_pair_friction([(boxes[1], boxes[2], 0.2, 0.15)])
    every = [(i, j, 0.2, 0.15) for k, i in enumerate(boxes) for j in boxes[k + 1:]]
    b.set_pair_friction(every)  # all block pairs at once: blocks √0.2, floor 0.4 / √0.2


@pytest.mark.parametrize("name", ALL)
def test_pair_friction_rejects_bad_values(name):
    b = rigid.make_backend(name, dt=DT)
    one = b.add_box(BoxSpec(center=(0, 0, 0.25), name="one", **BLOCK))
    two = b.add_box(BoxSpec(center=(0, 0, 0.75), name="two", **BLOCK))
    with pytest.raises(rigid.SpecError, match="dynamic_friction"):
        b.set_pair_friction([(one, two, 0.3, 0.4)])
    with pytest.raises(rigid.SpecError, match="static_friction"):
        b.set_pair_friction([(one, two, -0.1, 0.0)])
    with pytest.raises(rigid.SpecError, match="itself"):
        b.set_pair_friction([(one, one, 0.3, 0.2)])
    with pytest.raises(ValueError, match="handle"):
        b.set_pair_friction([(one, 17, 0.3, 0.2)])


# ----------------------------------------------------------------------- stacks
def case4(name):
    b = rigid.make_backend(name, dt=DT)
    floor(b)
    ys = [(0.1, 1.6), (1.8, 3.3), (3.4, 4.9)]
    names = []
    for level in (0, 1):
        for k, (y0, y1) in enumerate(ys):
            n = f"b{3 * level + k}"
            b.add_box(BoxSpec(center=(10.25, 0.5 * (y0 + y1), 0.25 + 0.5 * level), name=n,
                              **BLOCK))
            names.append(n)
    return b, names


@pytest.mark.parametrize("name", backends_with("contact"))
def test_case4_stack_rests(name):
    b, names = case4(name)
    start = [b.pose(k)[0] for k in range(1, 7)]
    for _ in range(2000):
        b.step()
    drift = max(np.linalg.norm(b.pose(k)[0] - s) for k, s in zip(range(1, 7), start))
    assert drift < 1e-4
    stack = rigid.contact_stack(b.contacts())
    assert stack.load_on("floor") == pytest.approx(6 * MASS * G, rel=0.005)
    for k in range(3):
        assert stack.supporters_of(f"b{k}") == ["floor"]
        assert stack.supporters_of(f"b{k + 3}") == [f"b{k}"]
        assert stack.load_on(f"b{k}") == pytest.approx(MASS * G, rel=0.005)
    text = stack.text()
    assert text.splitlines()[0] == "floor" and "└── b3" in text


def tipped_column(name, angle):
    """A 0.2 × 0.2 × 1.0 m column standing on an edge, tilted ``angle`` about y."""
    b = rigid.make_backend(name, dt=DT)
    floor(b)
    w, h = 0.2, 1.0
    z = 0.5 * h * math.cos(angle) + 0.5 * w * math.sin(angle)
    quat = (0.0, math.sin(angle / 2), 0.0, math.cos(angle / 2))
    body = b.add_box(BoxSpec(size=(w, w, h), center=(10.0, 2.5, z + 1e-4), orientation=quat))
    for _ in range(1200):  # rocking on its edges dies out within about 5 s
        b.step()
    _, q = b.pose(body)
    return 2 * math.degrees(math.acos(min(1.0, abs(q[3]))))


@pytest.mark.parametrize("name", backends_with("contact"))
def test_column_topples_past_balance_and_rights_before(name):
    balance = math.degrees(math.atan(0.2 / 1.0))
    assert tipped_column(name, math.radians(balance + 4)) > 80
    assert tipped_column(name, math.radians(balance - 4)) < 1


# ----------------------------------------------------------------- determinism
@pytest.mark.parametrize("name", backends_with("state"))
def test_determinism_and_state_restore(name):
    def run(b, steps):
        for k in range(steps):
            b.apply_wrench(1, (0.5 * MASS * G * math.sin(k * 0.1), 0, 0), (0, 0, 10.0))
            b.step()
        return [np.concatenate(b.pose(i)) for i in range(1, 3)]

    def make():
        b = rigid.make_backend(name, dt=DT)
        floor(b)
        b.add_box(BoxSpec(center=(10.25, 2.45, 0.25), name="b0", **BLOCK))
        b.add_box(BoxSpec(center=(10.25, 2.45, 0.75), name="b1", **BLOCK))
        return b

    first, second = make(), make()
    assert all(np.array_equal(p, q) for p, q in zip(run(first, 300), run(second, 300)))
    snapshot = first.state()
    assert _plain(snapshot), "a snapshot is plain data (a checkpoint stores it without pickle)"
    after = run(first, 200)
    first.restore(snapshot)
    assert all(np.array_equal(p, q) for p, q in zip(after, run(first, 200)))
    fresh = make()
    fresh.restore(snapshot)
    assert all(np.array_equal(p, q) for p, q in zip(after, run(fresh, 200)))


def _plain(value) -> bool:
    """Whether ``value`` is made of dicts, lists, tuples, arrays (no objects),
    bytes, numbers, strings and None only."""
    if value is None or isinstance(value, (bool, int, float, str, bytes, np.generic)):
        return True
    if isinstance(value, np.ndarray):
        return not value.dtype.hasobject
    if isinstance(value, (list, tuple)):
        return all(_plain(v) for v in value)
    if isinstance(value, dict):
        return all(_plain(k) and _plain(v) for k, v in value.items())
    return False


@pytest.mark.parametrize("name", [backend_param("pybullet"), backend_param("mujoco")])
def test_two_backends_of_an_engine_do_not_share_a_world(name):
    a = rigid.make_backend(name, dt=DT)
    b = rigid.make_backend(name, dt=DT)
    a.add_box(BoxSpec(center=(0, 0, 5.0), **BLOCK))
    b.add_box(BoxSpec(center=(0, 0, 5.0), **BLOCK))
    b.add_box(BoxSpec(center=(3, 0, 5.0), name="extra", **BLOCK))
    a.step()
    assert a.pose(0)[0][2] < 5.0 and b.pose(0)[0][2] == 5.0


@pytest.mark.parametrize("name", backends_with("contact"))
@pytest.mark.parametrize("substeps", [2, 4])
def test_substeps_keep_wrenches_and_contact_forces(name, substeps):
    b = rigid.make_backend(name, dt=DT, substeps=substeps)
    floor(b)
    body = b.add_box(BoxSpec(center=(10.25, 2.45, 0.25), name="b0", **BLOCK))
    for _ in range(100):
        b.step()
    stack = rigid.contact_stack(b.contacts())
    assert stack.load_on("floor") == pytest.approx(MASS * G, rel=0.005)
    free = b.add_box(BoxSpec(center=(0.0, 0.0, 50.0), name="free", **BLOCK))
    b.apply_wrench(free, (MASS, 0, 0), (0, 0, 0))
    b.step()
    assert b.velocity(free)[0][0] == pytest.approx(DT, rel=1e-9)
    assert b.pose(body)[0][2] == pytest.approx(0.25, abs=1e-4)
