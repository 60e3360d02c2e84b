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
        lib.plant(plant_values()), lib.reference(scene_number), lib.controller(kind, controller_preset(kind, preset))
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
