"""The C cores (``fmus/c_core/``) against the Python cores (``auv_core``): bit for bit.

The C cores repeat the Python arithmetic operation for operation (``fmus/c_core/README.md``), so every
comparison here is exact (the doubles' bits), from single functions on random inputs to 100 s closed
loops of the paper's relay-like presets, where a single differing bit would grow to metres. Messages of
every error are compared as text. The library is compiled once per session from ``fmus/c_core/*.c`` and
the test shim ``tests/c_cores_shim.c`` with the flags the C FMUs use.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import struct
import subprocess
import sys
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_long, c_size_t, c_void_p
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_core import dynamics, kinematics, reference
from auv_core.control import common, controller_preset, make_controller
from auv_core.control.presets import CONTROLLERS, available_presets
from auv_core.disturbance import Disturbance, disturbance_preset
from auv_core.params import ParameterError, initial_state, vehicle_preset
from auv_core.plant import Plant, clip, rk4_step, state_derivative
from auv_core.reaction_torque import reaction_torque

ROOT = Path(__file__).resolve().parent.parent
CORE_DIR = ROOT / "fmus" / "c_core"
SHIM = Path(__file__).resolve().parent / "c_cores_shim.c"
CFLAGS = ["-std=c99", "-O2", "-fPIC", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-shared"]

H = 0.01
STEPS = 10_000  # 100 s
KINDS = {"dlismc": 0, "pid": 1, "dlpid": 2}
DUAL_LOOP = {"dlismc", "dlpid"}
CASES = [(kind, preset) for kind in CONTROLLERS for preset in available_presets(kind)]
"""Every controller with every preset of controllers.toml (the PID has only ``paper``)."""
MESSAGE = 512

REAL, INTEGER, BOOLEAN, STRING = range(4)
RULES = ("any", "nonzero", "nonnegative", "positive", "bool", "model")
STATUS = {
    "OK": 0,
    "ParameterError": 1,
    "NonFiniteStateError": 2,
    "SingularAttitudeError": 3,
    "NonFiniteInputError": 4,
    "ValueError": 5,  # math domain error
    "RuntimeError": 6,  # commit() without a sample
}


class Parameter(ctypes.Structure):
    _fields_ = [("name", c_char_p), ("kind", c_int), ("rule", c_int), ("offset", c_size_t)]


class Table(ctypes.Structure):
    _fields_ = [("block", c_char_p), ("size", c_size_t), ("count", c_size_t), ("parameters", POINTER(Parameter))]


# ------------------------------------------------------------------------------------------ the library
@pytest.fixture(scope="session")
def lib(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("no gcc on this machine")
    out = tmp_path_factory.mktemp("c_cores") / "libauvcore.so"
    sources = sorted(str(p) for p in CORE_DIR.glob("*.c")) + [str(SHIM)]
    subprocess.run(["gcc", *CFLAGS, f"-I{CORE_DIR}", *sources, "-o", str(out), "-lm"], check=True)
    return Library(ctypes.CDLL(str(out)))


def doubles(values) -> ctypes.Array:
    values = list(values)
    return (c_double * len(values))(*values)


def buffer(size: int) -> ctypes.Array:
    """Zeroed storage of at least ``size`` bytes, aligned for doubles."""
    return (c_double * ((size + 7) // 8))()


def bits(values) -> list[int]:
    """The bit patterns of doubles: equal bits, not just equal values (0.0 vs -0.0, NaN payloads)."""
    return [struct.unpack("<q", struct.pack("<d", float(v)))[0] for v in values]


class Library:
    """The compiled cores with ctypes signatures, and helpers that fill their structs."""

    def __init__(self, dll: ctypes.CDLL) -> None:
        self.dll = dll
        dll.shim_sizeof.restype = c_size_t
        dll.shim_sizeof.argtypes = [c_char_p]
        dll.shim_cos_margin.restype = c_double
        dll.shim_plant_state.restype = c_void_p
        dll.shim_plant_state.argtypes = [c_void_p]
        dll.shim_vehicle_thruster.restype = c_void_p
        dll.shim_vehicle_thruster.argtypes = [c_void_p]
        dll.shim_controller_size.restype = c_size_t
        dll.shim_controller_state_size.restype = c_size_t
        dll.shim_controller_state_size.argtypes = [c_int]
        dll.shim_closed_loop.argtypes = [c_void_p, c_void_p, c_void_p, c_long, c_long, c_double, c_void_p, c_void_p,
                                         c_char_p, c_size_t]  # fmt: skip
        for name in ("auv_sat", "auv_wrap_angle"):
            getattr(dll, name).restype = c_double
            getattr(dll, name).argtypes = [c_double]
        dll.auv_filter_coefficient.restype = c_double
        dll.auv_filter_coefficient.argtypes = [c_double, c_double]
        dll.auv_clip.restype = c_double
        dll.auv_clip.argtypes = [c_double, c_double]
        dll.auv_reaction_torque.restype = c_double
        dll.auv_reaction_torque.argtypes = [c_double, c_double, c_void_p]
        dll.auv_mechanical_energy.restype = c_double
        dll.auv_mechanical_energy.argtypes = [c_void_p, c_void_p, c_void_p]
        dll.auv_limit_thrust.argtypes = [c_void_p, c_void_p, c_int, c_void_p, c_void_p]
        dll.auv_rk4_step.argtypes = [c_void_p, c_void_p, c_double, c_void_p, c_void_p]
        dll.auv_check_pitch.argtypes = [c_double, c_void_p, c_char_p, c_size_t]
        dll.auv_check_inputs.argtypes = [c_double, c_void_p, c_int, c_void_p, c_int, c_char_p, c_size_t]
        dll.auv_plant_step.argtypes = [c_void_p, c_double, c_double, c_void_p, c_void_p, c_char_p, c_size_t]
        dll.auv_reference_evaluate.argtypes = [c_void_p, c_double, c_void_p, c_void_p, c_void_p, c_char_p, c_size_t]
        dll.shim_controller_output.argtypes = [c_void_p, c_double, c_void_p, c_void_p, c_void_p, c_void_p, c_char_p,
                                               c_size_t]  # fmt: skip
        dll.shim_controller_commit.argtypes = [c_void_p, c_double, c_char_p, c_size_t]
        dll.auv_format_repr.argtypes = [c_double, c_char_p, c_size_t]
        dll.auv_format_g.argtypes = [c_double, c_int, c_char_p, c_size_t]

    def __getattr__(self, name: str):
        return getattr(self.dll, name)

    def sizeof(self, type_name: str) -> int:
        size = self.dll.shim_sizeof(type_name.encode())
        assert size > 0, type_name
        return size

    def table(self, block: str) -> list[tuple[str, int, str, int]]:
        t = Table.in_dll(self.dll, f"auv_{block}_parameter_table")
        return [(p.name.decode(), p.kind, RULES[p.rule], p.offset) for p in t.parameters[: t.count]]

    def params(self, block: str, values: dict) -> ctypes.Array:
        """A parameter struct of ``block`` filled by name from ``values`` (every field must be given)."""
        t = Table.in_dll(self.dll, f"auv_{block}_parameter_table")
        out = buffer(t.size)
        out.keep = []  # the strings the struct points to
        base = ctypes.addressof(out)
        for name, kind, _, offset in self.table(block):
            value = values[name]
            if kind == REAL:
                c_double.from_address(base + offset).value = float(value)
            elif kind in (INTEGER, BOOLEAN):
                c_int.from_address(base + offset).value = int(value)
            else:
                text = ctypes.create_string_buffer(str(value).encode())
                out.keep.append(text)
                c_void_p.from_address(base + offset).value = ctypes.addressof(text)
        return out

    def vehicle(self, values: dict | None = None) -> ctypes.Array:
        """An AuvVehicle derived from vehicle parameters (the stand-in by default)."""
        values = vehicle_preset("standin").as_dict() if values is None else values
        out, message = buffer(self.sizeof("AuvVehicle")), ctypes.create_string_buffer(MESSAGE)
        assert self.dll.auv_vehicle_init(out, self.params("vehicle", values), message, MESSAGE) == 0, message.value
        return out

    def controller(self, kind: str, parameters: dict) -> ctypes.Array:
        c, message = buffer(self.dll.shim_controller_size()), ctypes.create_string_buffer(MESSAGE)
        status = self.dll.shim_controller_init(c, KINDS[kind], self.params(kind, parameters), message, MESSAGE)
        assert status == 0, message.value
        return c

    def plant(self, values: dict) -> ctypes.Array:
        plant, message = buffer(self.sizeof("AuvPlant")), ctypes.create_string_buffer(MESSAGE)
        assert self.dll.auv_plant_init(plant, self.params("plant", values), message, MESSAGE) == 0, message.value
        return plant

    def plant_state(self, plant) -> list[float]:
        """eta_nu (12), tau_applied (6), reaction_torque of an AuvPlant."""
        return list((c_double * 19).from_address(self.dll.shim_plant_state(plant)))

    def reference(self, number: int) -> ctypes.Array:
        ref, message = buffer(self.sizeof("AuvReference")), ctypes.create_string_buffer(MESSAGE)
        params = self.params("reference", reference_values(number))
        status = self.dll.auv_reference_init(ref, params, self.scene_table(), message, MESSAGE)
        assert status == 0, message.value
        return ref

    def scene_table(self):
        """The AuvSceneTable of scenes.toml, built from auv_core.reference.scene() (what a builder generates)."""
        numbers = reference.available_scenes()
        size = Table.in_dll(self.dll, "auv_reference_parameter_table").size
        storage = buffer(size * len(numbers))
        for i, number in enumerate(numbers):
            one = self.params("reference", scene_values(number))
            ctypes.memmove(ctypes.addressof(storage) + i * size, one, size)

        class SceneTable(ctypes.Structure):
            _fields_ = [("count", c_size_t), ("scenes", c_void_p)]

        table = SceneTable(len(numbers), ctypes.addressof(storage))
        table.keep = storage
        return byref(table)


def scene_values(number: int) -> dict:
    """Scene ``number`` of scenes.toml as Reference parameters: an entry of the scene table."""
    values = {"scene": number}
    for name, c in zip(reference.COORDINATES, reference.scene(number).coordinates, strict=True):
        values.update({f"{name}_d_{key}": getattr(c, key) for key in reference.COEFFICIENTS})
    return values


def reference_values(number: int) -> dict:
    """The Reference FMU's parameters selecting scene ``number``, the coefficients at their start values."""
    return scene_values(1) | {"scene": number}


def plant_values(**changes) -> dict:
    values = vehicle_preset("standin").as_dict()
    values.update({f"{n}0": x for n, x in zip(common.MEASURED, initial_state(), strict=True)})
    values["substeps"] = 1
    return values | changes


# ------------------------------------------------------------------------------------ Python closed loop
def python_closed_loop(kind: str, preset: str, scene_number: int, steps: int = STEPS):
    """The core loop of tests/test_control_closed_loop.py; rows as shim_closed_loop writes them, plus the
    reference inputs and the disturbance at each t_n (for replays)."""
    controller = make_controller(kind, controller_preset(kind, preset))
    plant = Plant(vehicle_preset("standin"), initial_state())
    disturbance, path = Disturbance(disturbance_preset("paper")), reference.scene(scene_number)
    rows, refs, dist = [], [], []
    zeros = [0.0] * 6
    for n in range(steps):
        t = n * H
        eta_d, eta_d_dot, eta_d_ddot = path(t)
        ref = eta_d + eta_d_dot + eta_d_ddot
        state = list(plant.state)
        tau = controller.output(t, plant.state, ref)
        nu_d = controller.virtual_velocity if kind in DUAL_LOOP else zeros
        controller.commit(H)
        tau_d = disturbance(t)
        plant.step(t, H, tau, tau_d)
        rows.append([*state, *tau, *nu_d])
        refs.append(ref)
        dist.append(tau_d)
    return np.array(rows), np.array(refs), np.array(dist)


@pytest.fixture(scope="module")
def python_runs():
    """(kind, preset, scene) -> the Python closed loop, each computed once."""
    cache = {}

    def get(kind, preset, scene_number):
        key = (kind, preset, scene_number)
        if key not in cache:
            cache[key] = python_closed_loop(*key)
        return cache[key]

    return get


def c_closed_loop(lib, kind, preset, scene_number, tau_d, n0=0, n1=STEPS, objects=None):
    plant, ref, controller = objects or (
        lib.plant(plant_values()),
        lib.reference(scene_number),
        lib.controller(kind, controller_preset(kind, preset)),
    )
    log, message = np.zeros((n1 - n0, 24)), ctypes.create_string_buffer(MESSAGE)
    tau_d = np.ascontiguousarray(tau_d, dtype=np.float64)
    status = lib.shim_closed_loop(plant, ref, controller, n0, n1, H, tau_d.ctypes.data, log.ctypes.data, message,
                                  MESSAGE)  # fmt: skip
    assert status == 0, message.value
    return log, (plant, ref, controller)


def assert_bits_equal(c, python, what=""):
    c, python = np.asarray(c, dtype=np.float64), np.asarray(python, dtype=np.float64)
    assert c.shape == python.shape
    differ = c.view(np.int64) != python.view(np.int64)
    if differ.any():
        first = np.argwhere(differ)[0]
        raise AssertionError(f"{what}: first difference at {tuple(first)}: C {c[tuple(first)]!r} Python "
                             f"{python[tuple(first)]!r}; {int(differ.sum())} values differ")  # fmt: skip


# --------------------------------------------------------------------------------------- closed loops
@pytest.mark.parametrize("scene_number", [1, 2])
@pytest.mark.parametrize("kind,preset", CASES)
def test_c_closed_loop_equals_the_python_closed_loop_bit_for_bit_over_100_s(lib, python_runs, kind, preset,
                                                                            scene_number):  # fmt: skip
    rows, _, dist = python_runs(kind, preset, scene_number)
    log, _ = c_closed_loop(lib, kind, preset, scene_number, dist)
    assert_bits_equal(log, rows, f"{kind} {preset} scene {scene_number}")


# ------------------------------------------------------------------------------------ parameter tables
def python_slave(script: str, class_name: str):
    """An instance of one of our Python FMU slave classes, built in-process (no FMU archive)."""
    import importlib.util

    from fmus import auvfmu

    added = sys.modules.setdefault("auvfmu", auvfmu) is auvfmu and "auvfmu" not in _PRELOADED
    try:
        spec = importlib.util.spec_from_file_location(f"_c_cores_{Path(script).stem}", ROOT / "fmus" / script)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return getattr(module, class_name)(instance_name="c_cores", resources=None)
    finally:
        if added:
            del sys.modules["auvfmu"]  # leave the process as it was for FMUs loaded later


_PRELOADED = set(sys.modules)
SLAVES = {
    "plant": ("auv_plant/auv_plant_fmu.py", "AuvPlant"),
    "reference": ("reference/reference_fmu.py", "Reference"),
    "dlismc": ("dlismc_controller/dlismc_controller_fmu.py", "DlismcController"),
    "pid": ("pid_controllers/pid_controller_fmu.py", "PidController"),
    "dlpid": ("pid_controllers/dlpid_controller_fmu.py", "DlpidController"),
}


@pytest.fixture(scope="module")
def slaves():
    return {block: python_slave(*where) for block, where in SLAVES.items()}


@pytest.mark.parametrize("block", list(SLAVES))
def test_parameter_struct_fields_are_the_fmu_parameters_in_declaration_order(lib, slaves, block):
    slave = slaves[block]
    kinds = {float: REAL, int: INTEGER, bool: BOOLEAN, str: STRING}
    python = [(slave.vars[vr].name, kinds[type(slave.values[vr])]) for vr in slave._param_vrs]
    table = lib.table(block)
    assert [(name, kind) for name, kind, _, _ in table] == python
    if block in KINDS:  # the rules of the controllers' ParameterSpecs
        assert [rule for _, _, rule, _ in table] == [spec.rule for spec in CONTROLLERS[block].PARAMETERS]
    # The table covers the struct: distinct, increasing offsets, the last field ending within it.
    offsets = [offset for _, _, _, offset in table]
    assert offsets == sorted(set(offsets))
    size = Table.in_dll(lib.dll, f"auv_{block}_parameter_table").size
    assert offsets[-1] + 8 <= size <= offsets[-1] + 16


def test_cos_margin_is_the_double_python_computes(lib):
    assert bits([lib.shim_cos_margin()]) == bits([math.sin(kinematics.PITCH_SINGULARITY_MARGIN)])


# ------------------------------------------------------------------------------------------ messages
def c_text(fn, *args) -> str:
    out = ctypes.create_string_buffer(64)
    fn(*args, out, 64)
    return out.value.decode()


@settings(max_examples=500)
@given(st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([1e16, 1e15, 1e-4, 1e-5, 0.1, -0.0, 5e-324]))
def test_values_are_spelled_as_python_repr_and_format_g(lib, x):
    assert c_text(lib.auv_format_repr, x) == repr(x)
    for precision in (6, 9):
        assert c_text(lib.auv_format_g, x, precision) == format(x, f".{precision}g")


# -------------------------------------------------------------------------------------------- functions
angles = st.floats(-20.0, 20.0)
speeds = st.floats(-10.0, 10.0)
vectors6 = st.lists(speeds, min_size=6, max_size=6)


def out6(fn, *args) -> list[float]:
    out = (c_double * 6)()
    fn(*args, out)
    return list(out)


@settings(max_examples=300)
@given(st.tuples(angles, angles, angles), st.lists(speeds, min_size=3, max_size=3), vectors6, vectors6)
def test_kinematics_equal_python_bit_for_bit(lib, attitude, position, nu, rate):
    phi, theta, psi = attitude
    eta = [*position, phi, theta, psi]
    R, T = (c_double * 9)(), (c_double * 9)()
    lib.auv_rotation_matrix(c_double(phi), c_double(theta), c_double(psi), R)
    lib.auv_attitude_transform(c_double(phi), c_double(theta), T)
    assert bits(R) == bits(kinematics.rotation_matrix(phi, theta, psi))
    assert bits(T) == bits(kinematics.attitude_transform(phi, theta))
    assert bits(out6(lib.auv_eta_dot, doubles(eta), doubles(nu))) == bits(kinematics.eta_dot(eta, nu))
    assert bits(out6(lib.auv_body_velocity, doubles(eta), doubles(rate))) == bits(kinematics.body_velocity(eta, rate))


def python_outcome(fn, *args):
    """(status, message) of calling a Python core function: 0 and "" when it returns."""
    try:
        fn(*args)
    except (ArithmeticError, ValueError, RuntimeError) as exc:
        return STATUS[type(exc).__name__], str(exc)
    return 0, ""


@pytest.mark.parametrize("theta", [math.pi / 2, -math.pi / 2, math.pi / 2 - 9.9e-4, math.pi / 2 - 1.1e-3,
                                   3 * math.pi / 2, 1.0, math.nan])  # fmt: skip
@pytest.mark.parametrize("time", [None, 12.345678901])
def test_pitch_check_agrees_with_python_and_says_the_same(lib, theta, time):
    message = ctypes.create_string_buffer(MESSAGE)
    status = lib.auv_check_pitch(theta, None if time is None else byref(c_double(time)), message, MESSAGE)
    expected = python_outcome(kinematics.check_pitch, theta, time)
    assert (status, message.value.decode() if status else "") == expected


@st.composite
def vehicles(draw) -> dict:
    """Valid vehicle parameters (VehicleParams.validate passes) spread over the physical ranges."""
    m0, zG = draw(st.floats(1.0, 1000.0)), draw(st.floats(-0.3, 0.3))
    coupling = m0 * zG**2
    inertia = st.floats(0.5, 200.0)
    return vehicle_preset("standin").as_dict() | {
        "m0": m0, "zG": zG, "Ixx": coupling + draw(inertia), "Iyy": coupling + draw(inertia), "Izz": draw(inertia),
        "dt1": draw(st.floats(0.0, 200.0)), "dt2": draw(st.floats(0.0, 200.0)), "d1": draw(st.floats(0.0, 200.0)),
        "d2": draw(st.floats(0.0, 200.0)), "K_T": draw(st.floats(0.1, 1.0)), "K_Q": draw(st.floats(0.0, 0.2)),
        "D_p": draw(st.floats(0.05, 0.5)), "sigma": draw(st.sampled_from([1.0, -1.0])),
        "g": draw(st.floats(1.0, 10.0)), "tau_max": draw(st.floats(1.0, 500.0)), "c_cor": draw(st.sampled_from([1, 2])),
        "reaction_torque_mode": draw(st.sampled_from(["propeller", "paper", "off"])),
    }  # fmt: skip


def python_vehicle(values: dict):
    from auv_core.params import VehicleParams

    return VehicleParams(**values).validate()


@settings(max_examples=200)
@given(vehicles(), st.lists(angles, min_size=6, max_size=6), vectors6, st.lists(st.floats(-300, 300), min_size=6,
                                                                                max_size=6))  # fmt: skip
def test_dynamics_equal_python_bit_for_bit(lib, values, eta, nu, tau):
    v, p = lib.vehicle(values), python_vehicle(values)
    eta_c, nu_c, tau_c = doubles(eta), doubles(nu), doubles(tau)
    assert bits(out6(lib.auv_nonlinear_terms, eta_c, nu_c, v)) == bits(dynamics.nonlinear_terms(eta, nu, p))
    assert bits(out6(lib.auv_solve_mass, tau_c, v)) == bits(dynamics.solve_mass(tau, p))
    assert bits(out6(lib.auv_accelerations, eta_c, nu_c, tau_c, v)) == bits(dynamics.accelerations(eta, nu, tau, p))
    M = (c_double * 36)()
    lib.auv_mass_matrix(v, M)
    assert bits(M) == bits(x for row in dynamics.mass_matrix(p) for x in row)
    assert bits([lib.auv_mechanical_energy(eta_c, nu_c, v)]) == bits([dynamics.mechanical_energy(eta, nu, p)])
    state, derivative, after = doubles(eta + nu), (c_double * 12)(), (c_double * 12)()
    assert lib.auv_state_derivative(state, tau_c, v, derivative) == 0
    assert bits(derivative) == bits(state_derivative(eta + nu, tau, p))
    assert lib.auv_rk4_step(state, tau_c, 0.01, v, after) == 0
    assert bits(after) == bits(rk4_step(eta + nu, tau, 0.01, p))
    thruster = lib.shim_vehicle_thruster(v)
    for tau_u, tau_p in zip(tau, reversed(tau), strict=True):
        assert bits([lib.auv_reaction_torque(tau_u, tau_p, thruster)]) == bits([reaction_torque(tau_u, tau_p, p)])


@settings(max_examples=300)
@given(st.floats(allow_nan=False) | st.sampled_from([math.pi, -math.pi, 3 * math.pi, -5 * math.pi, 2 * math.pi, 0.0]),
       st.floats(0.0, 1.0), st.floats(1e-4, 1.0))  # fmt: skip
def test_scalar_helpers_equal_python_bit_for_bit(lib, x, time_constant, h):
    finite = math.isfinite(x)
    assert bits([lib.auv_sat(x)]) == bits([common.sat(x)])
    assert bits([lib.auv_clip(x, 200.0)]) == bits([clip(x, 200.0)])
    if finite:
        assert bits([lib.auv_wrap_angle(x)]) == bits([common.wrap_angle(x)])
    assert bits([lib.auv_filter_coefficient(h, time_constant)]) == bits([common.filter_coefficient(h, time_constant)])


@settings(max_examples=200)
@given(vehicles(), st.lists(st.floats(-600, 600), min_size=6, max_size=6), st.booleans())
def test_thrust_limiting_with_compensation_equals_python(lib, values, tau, compensate):
    p = python_vehicle(values)
    python_tau = list(tau)
    out, clipped, _ = common.limit_thrust(python_tau, p, compensate)
    c_tau, c_out, c_clipped, vehicle = doubles(tau), (c_double * 6)(), (c_int * 6)(), lib.vehicle(values)
    lib.auv_limit_thrust(c_tau, lib.shim_vehicle_thruster(vehicle), compensate, c_out, c_clipped)
    assert bits(c_out) == bits(out) and list(c_clipped) == [int(c) for c in clipped]
    assert bits(c_tau) == bits(python_tau)  # tau_p compensated in place, as in Python


@settings(max_examples=200)
@given(st.integers(0, 29), st.sampled_from([math.nan, math.inf, -math.inf]), st.integers(0, 12), st.integers(0, 18),
       st.floats(0.0, 1e3))  # fmt: skip
def test_nonfinite_input_check_names_the_input_python_names(lib, where, bad, n_measured, n_reference, time):
    measured, ref = [0.5] * 12, [0.25] * 18
    (measured if where < 12 else ref)[where % 12 if where < 12 else where - 12] = bad
    message = ctypes.create_string_buffer(MESSAGE)
    status = lib.auv_check_inputs(time, doubles(measured), n_measured, doubles(ref), n_reference, message, MESSAGE)
    expected = python_outcome(common.check_inputs, time, measured, n_measured, ref, n_reference)
    assert (status, message.value.decode() if status else "") == expected


coefficients = st.lists(st.floats(-50.0, 50.0), min_size=30, max_size=30)


@settings(max_examples=200)
@given(coefficients, st.floats(0.0, 1000.0))
def test_reference_paths_equal_python_bit_for_bit(lib, values, t):
    names = [f"{c}_d_{k}" for c in reference.COORDINATES for k in reference.COEFFICIENTS]
    params = lib.params("reference", dict(zip(names, values, strict=True)) | {"scene": 0})
    ref, message = buffer(lib.sizeof("AuvReference")), ctypes.create_string_buffer(MESSAGE)
    assert lib.auv_reference_init(ref, params, lib.scene_table(), message, MESSAGE) == 0
    path = reference.Trajectory(tuple(reference.Coordinate(*values[5 * k : 5 * k + 5]) for k in range(6)))
    pos, vel, acc = (c_double * 6)(), (c_double * 6)(), (c_double * 6)()
    assert lib.auv_reference_evaluate(ref, t, pos, vel, acc, message, MESSAGE) == 0
    assert bits([*pos, *vel, *acc]) == bits([x for part in path(t) for x in part])


@pytest.mark.parametrize("number", reference.available_scenes())
def test_built_in_scenes_follow_scenes_toml_bit_for_bit(lib, number):
    ref, path = lib.reference(number), reference.scene(number)
    pos, vel, acc, message = (c_double * 6)(), (c_double * 6)(), (c_double * 6)(), ctypes.create_string_buffer(8)
    for n in range(0, STEPS, 7):
        assert lib.auv_reference_evaluate(ref, n * H, pos, vel, acc, message, 8) == 0
        assert bits([*pos, *vel, *acc]) == bits([x for part in path(n * H) for x in part])


# ------------------------------------------------------------------------------------------------ plant
def step_c_plant(lib, plant, time, h, tau, tau_d):
    message = ctypes.create_string_buffer(MESSAGE)
    status = lib.auv_plant_step(plant, time, h, doubles(tau), doubles(tau_d), message, MESSAGE)
    return status, message.value.decode() if status else ""


def test_plant_over_100_s_of_scene_1_with_held_inputs_equals_python_bit_for_bit(lib, python_runs):
    rows, _, dist = python_runs("dlismc", "tuned", 1)  # the thrust and disturbance of a real closed loop
    plant, python = lib.plant(plant_values()), Plant(vehicle_preset("standin"), initial_state())
    states = np.zeros((STEPS, 19))
    for n in range(STEPS):
        assert step_c_plant(lib, plant, n * H, H, rows[n, 12:18], dist[n]) == (0, "")
        python.step(n * H, H, rows[n, 12:18].tolist(), dist[n].tolist())
        states[n] = [*python.state, *python.tau_applied, python.reaction_torque]
        if n + 1 < STEPS:
            assert_bits_equal(rows[n + 1, :12], python.state, "the recorded loop")
        assert_bits_equal(lib.plant_state(plant), states[n], f"step {n}")


@pytest.mark.parametrize("changes", [{"substeps": 3}, {"reaction_torque_mode": "paper", "c_cor": 2},
                                     {"reaction_torque_mode": "off", "sigma": -1.0, "zG": 0.2}])  # fmt: skip
def test_plant_substeps_modes_and_clipping_equal_python(lib, python_runs, changes):
    rows, _, dist = python_runs("dlismc", "tuned", 1)
    values = plant_values(**changes)
    plant = lib.plant(values)
    vehicle = vehicle_preset("standin").replace(**{k: v for k, v in changes.items() if k != "substeps"})
    python = Plant(vehicle.validate(), initial_state(), values["substeps"])
    for n in range(2000):
        tau = (3.0 * rows[n, 12:18]).tolist()  # beyond the thruster limit: clipped
        assert step_c_plant(lib, plant, n * H, H, tau, dist[n]) == (0, "")
        python.step(n * H, H, tau, dist[n].tolist())
        assert_bits_equal(lib.plant_state(plant), [*python.state, *python.tau_applied, python.reaction_torque])


def python_step_outcome(python, time, h, tau, tau_d):
    try:
        python.step(time, h, tau, tau_d)
    except (ArithmeticError, ValueError) as exc:
        return STATUS[type(exc).__name__], str(exc)
    return 0, ""


@pytest.mark.parametrize("what,substeps,theta0,tau_d", [
    ("a NaN disturbance: the state becomes NaN", 1, 0.0, [0.0, 0.0, math.nan, 0.0, 0.0, 0.0]),
    ("a pitch moment that turns theta into 90 degrees", 1, math.pi / 2 - 0.003, [0.0, 0.0, 0.0, 0.0, 300.0, 0.0]),
    ("an overflow: infinite angles inside a stage (math domain error)", 2, 0.0, [0.0, 0.0, 0.0, 0.0, 1e308, 0.0]),
    ("an overflow within one step: an infinite state", 1, 0.0, [1e308, 0.0, 0.0, 0.0, 1e308, 0.0]),
])  # fmt: skip
def test_plant_step_errors_say_what_python_says_and_keep_the_last_good_state(lib, what, substeps, theta0, tau_d):
    plant = lib.plant(plant_values(substeps=substeps, theta0=theta0))
    state0 = list(initial_state())
    state0[4] = theta0
    python = Plant(vehicle_preset("standin"), state0, substeps)
    for n in range(300):
        expected = python_step_outcome(python, n * H, H, [0.0] * 6, tau_d)
        before = lib.plant_state(plant)
        got = step_c_plant(lib, plant, n * H, H, [0.0] * 6, tau_d)
        assert got == expected, what
        if got[0]:
            assert_bits_equal(lib.plant_state(plant), before, "a failed step changed the state")
            return
    raise AssertionError(f"{what}: no error in 300 steps")


# ------------------------------------------------------------------------------------------ controllers
class CController:
    """A C controller core through the shim, called like the Python cores."""

    def __init__(self, lib, kind, parameters):
        self.lib, self.kind = lib, kind
        self.c = lib.controller(kind, parameters)
        self.message = ctypes.create_string_buffer(MESSAGE)

    def output(self, t, measured, ref):
        tau, nu_d = (c_double * 6)(), (c_double * 6)()
        status = self.lib.shim_controller_output(self.c, t, doubles(measured), doubles(ref), tau, nu_d, self.message,
                                                 MESSAGE)  # fmt: skip
        return status, (list(tau), list(nu_d)) if status == 0 else self.message.value.decode()

    def commit(self, h):
        status = self.lib.shim_controller_commit(self.c, h, self.message, MESSAGE)
        return status, self.message.value.decode() if status else ""

    def get_state(self) -> bytes:
        size = self.lib.shim_controller_state_size(KINDS[self.kind])
        state = buffer(size)
        self.lib.shim_controller_get_state(self.c, state)
        return ctypes.string_at(state, size)

    def set_state(self, state: bytes) -> None:
        self.lib.shim_controller_set_state(self.c, ctypes.create_string_buffer(state, len(state)))


@pytest.mark.parametrize("kind,preset", CASES)
def test_controllers_replaying_a_real_closed_loop_equal_python_bit_for_bit(lib, python_runs, kind, preset):
    rows, refs, _ = python_runs(kind, preset, 1)
    c = CController(lib, kind, controller_preset(kind, preset))
    for n in range(STEPS):
        status, (tau, nu_d) = c.output(n * H, rows[n, :12], refs[n])
        assert status == 0
        assert_bits_equal(tau + nu_d, rows[n, 12:24], f"{kind} {preset} sample {n}")
        assert c.commit(H) == (0, "")


VARIANTS = {
    "anti-windup, compensation switched": lambda p: {"anti_windup": True,
                                                     "compensate_reaction_torque": not p["compensate_reaction_torque"]},
    "paper reaction torque, unfiltered": lambda p: {"reaction_torque_mode": "paper", "compensate_reaction_torque": True}
    | {k: 0.0 for k in p if k.endswith("filter_time")},
    "no reaction torque, left-handed, slow filters": lambda p: {"reaction_torque_mode": "off", "sigma": -1.0}
    | {k: 0.5 for k in p if k.endswith("filter_time")},
}  # fmt: skip


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("kind,preset", CASES)
def test_controller_options_and_varying_steps_equal_python_bit_for_bit(lib, python_runs, kind, preset, variant):
    rows, refs, _ = python_runs(kind, preset, 2 if variant.startswith("anti") else 1)
    parameters = controller_preset(kind, preset)
    parameters |= VARIANTS[variant](parameters)
    python, c = make_controller(kind, parameters), CController(lib, kind, parameters)
    t = 0.0
    for n in range(0, STEPS, 5):
        h = (0.01, 0.02, 0.005)[n % 3]  # the filters see the actual previous step
        for _ in range(1 + n % 2):  # outputs read more than once at a communication point
            tau = python.output(t, rows[n, :12].tolist(), refs[n].tolist())
            status, (c_tau, c_nu_d) = c.output(t, rows[n, :12], refs[n])
            assert status == 0
            assert_bits_equal(c_tau, tau, f"{variant}: tau at {t}")
            if kind in DUAL_LOOP:
                assert_bits_equal(c_nu_d, python.virtual_velocity, f"{variant}: nu_d at {t}")
        python.commit(h)
        assert c.commit(h) == (0, "")
        t += h


@pytest.mark.parametrize("kind", list(KINDS))
def test_controller_input_errors_and_commit_without_sample_say_what_python_says(lib, kind):
    parameters = controller_preset(kind, "paper")
    python, c = make_controller(kind, parameters), CController(lib, kind, parameters)
    assert c.commit(H) == python_outcome(python.commit, H)  # no sample yet
    measured, ref = list(initial_state()), [0.0] * 18
    cases = [({i: bad}, {}) for i in range(12) for bad in (math.nan, math.inf)]
    cases += [({}, {i: bad}) for i in range(18) for bad in (math.nan, -math.inf)]
    # Finite inputs whose angle error overflows to infinity: math.remainder raises "math domain error".
    cases += [({5: 1e308}, {5: -1e308}), ({3: -1e308}, {3: 1e308})]
    for m_changes, r_changes in cases:
        m, r = list(measured), list(ref)
        for i, value in m_changes.items():
            m[i] = value
        for i, value in r_changes.items():
            r[i] = value
        status, got = c.output(7.25, m, r)
        expected = python_outcome(python.output, 7.25, m, r)
        assert (status, got if status else "") == expected, (m_changes, r_changes)
    assert expected == (STATUS["ValueError"], "math domain error")
    if kind != "dlismc":  # the PID banks wrap the difference of measured angles too
        m = list(measured)
        m[3] = -1e308
        assert c.output(1.0, m, ref)[0] == 0 and c.commit(H) == (0, "")
        python.output(1.0, m, ref)
        python.commit(H)
        m[3] = 1e308
        assert c.output(1.01, m, ref) == python_outcome(python.output, 1.01, m, ref) == (5, "math domain error")
    assert c.output(7.25, measured, ref)[0] == 0 and c.commit(H) == (0, "")


@pytest.mark.parametrize("kind,preset", CASES)
def test_saved_state_restored_mid_run_repeats_the_run_bit_for_bit(lib, python_runs, kind, preset):
    rows, _, dist = python_runs(kind, preset, 2)
    half = STEPS // 2
    first, objects = c_closed_loop(lib, kind, preset, 2, dist, 0, half)
    plant, ref, controller = objects
    plant_state = ctypes.string_at(lib.shim_plant_state(plant), lib.sizeof("AuvPlantState"))  # memcpy: the FMU state
    saved = buffer(lib.shim_controller_state_size(KINDS[kind]))
    lib.shim_controller_get_state(controller, saved)
    second, _ = c_closed_loop(lib, kind, preset, 2, dist, half, STEPS, objects)
    assert_bits_equal(np.vstack([first, second]), rows, "uninterrupted")

    # Into fresh instances (as an FMU restores a state: built from the parameters, then the state set) ...
    fresh_plant, fresh = lib.plant(plant_values()), lib.controller(kind, controller_preset(kind, preset))
    ctypes.memmove(lib.shim_plant_state(fresh_plant), plant_state, len(plant_state))
    lib.shim_controller_set_state(fresh, saved)
    again, _ = c_closed_loop(lib, kind, preset, 2, dist, half, STEPS, (fresh_plant, ref, fresh))
    assert_bits_equal(again, second, "restored into fresh instances")
    # ... and back into the same ones after they ran on, with a sample pending that the restore drops.
    CController.output(type("C", (), {"lib": lib, "c": controller, "message": ctypes.create_string_buffer(8)}),
                       STEPS * H, rows[-1, :12], [0.0] * 18)  # fmt: skip
    assert lib.shim_controller_pending(controller) == 1
    ctypes.memmove(lib.shim_plant_state(plant), plant_state, len(plant_state))
    lib.shim_controller_set_state(controller, saved)
    assert lib.shim_controller_pending(controller) == 0
    rewound, _ = c_closed_loop(lib, kind, preset, 2, dist, half, STEPS, objects)
    assert_bits_equal(rewound, second, "rewound")


# ------------------------------------------------------------------------------------- parameter checks
def bad_values(kind: int, name: str) -> list:
    if kind == REAL:
        return [math.nan, math.inf, -1.0, 0.0, -0.0, 1e-300] + ([3.0, 0.5] if name == "sigma" else [])
    if kind == INTEGER:
        return [0, 3, -1]
    if kind == STRING:
        return ["Propeller", "it's", 'say "off"', "tab\\there", ""]
    return [True, False]


def python_check(block: str, slaves, values: dict):
    """(status, message) of the Python twin building its model from ``values``: the FMU's initialize_model
    for the plant and the reference, the core (as ControllerSlave builds it) for the controllers."""
    try:
        if block in KINDS:
            make_controller(block, values)
        else:
            slave = slaves[block]
            for name, value in values.items():
                slave.values[slave.vr(name)] = value
            slave.initialize_model()
    except ParameterError as exc:
        return 1, str(exc)
    return 0, ""


def c_check(lib, block: str, values: dict):
    message = ctypes.create_string_buffer(MESSAGE)
    if block == "reference":
        status = lib.auv_reference_check(lib.params(block, values), lib.scene_table(), message, MESSAGE)
    else:
        status = getattr(lib, f"auv_{block}_check")(lib.params(block, values), message, MESSAGE)
    return status, message.value.decode() if status else ""


BASES = {
    "plant": [plant_values(), plant_values(zG=0.5, Ixx=60.0)],
    "reference": [reference_values(1), reference_values(0), reference_values(2)],
    **{kind: [controller_preset(kind, "paper")] for kind in KINDS},
}


@pytest.mark.parametrize("block", list(BASES))
def test_every_parameter_check_says_what_python_says(lib, slaves, block):
    checked = errors = 0
    for base in BASES[block]:
        assert c_check(lib, block, base) == python_check(block, slaves, base) == (0, "")
        for name, kind, _, _ in lib.table(block):
            for bad in bad_values(kind, name):
                values = base | {name: bad}
                expected = python_check(block, slaves, values)
                assert c_check(lib, block, values) == expected, (name, bad)
                checked, errors = checked + 1, errors + bool(expected[0])
    assert errors > checked // 3  # most cases are errors, not all (e.g. 0.0 for an "any" gain)


@pytest.mark.parametrize("theta0", [math.pi / 2 - 5e-4, -math.pi / 2, math.pi / 2 - 2e-3])
def test_initial_pitch_near_90_degrees_is_rejected_as_python_rejects_it(lib, slaves, theta0):
    values = plant_values(theta0=theta0)
    assert c_check(lib, "plant", values) == python_check("plant", slaves, values)
