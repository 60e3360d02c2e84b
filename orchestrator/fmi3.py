"""The FMI 3.0 co-simulation functions of one FMU library, one to one, as raw ctypes calls.

The FMI 3.0 twin of :mod:`orchestrator.fmi2`, for the part of FMI 3.0 the master uses: co-simulation
without event mode or early return, and the get and set functions of every type of :mod:`orchestrator.types`
(``fmi3Float64`` as Real, ``fmi3Int32`` as Integer, ``fmi3Float32``, ``fmi3Int8`` ... ``fmi3UInt64``,
``fmi3Boolean`` (a C ``bool``, one byte), ``fmi3String``, ``fmi3Binary`` (sizes and pointers)).
Each function returns the FMI status as the FMU returned it and raises nothing; the caller
(:class:`orchestrator.fmu.Fmi3Instance`) decides what a status means.

What differs from FMI 2.0, as the signatures here show (FMI 3.0 standard, section 2.3 and 4.2):
there is no ``fmi2SetupExperiment`` (tolerance, start and stop time go to ``fmi3EnterInitializationMode``);
getters and setters take the number of values besides the number of value references (arrays; a scalar
has one value each); ``fmi3DoStep`` returns through pointers whether the FMU asks to end the simulation
(``terminateSimulation``), whether it returned early and how far it got (``lastSuccessfulTime``) instead of
``fmi2GetBooleanStatus``/``fmi2GetRealStatus``; the resource location is a native path with a trailing
separator, not a URI; and the log callback gets the message already formatted (no printf arguments), so
ctypes can take it directly.
"""

from __future__ import annotations

import os
from ctypes import CFUNCTYPE, POINTER, c_bool, c_char_p, c_double, c_int, c_size_t, c_uint32, c_void_p
from pathlib import Path

import fmpy

from . import fmi2, types
from .fmi2 import FmiLibrary, LibraryError

Instance = c_void_p
VR = POINTER(c_uint32)
TYPES = {t.name: t.fmi3 for t in types.TYPES.values() if t.name != "Enumeration"}
"""The FMI 3.0 function family of each type the master presents (Real -> Float64, Integer -> Int32, Int8 ...)."""
CTYPES = {t.name: t.ctype3 for t in types.TYPES.values() if t.name != "Enumeration"}
LOG_MESSAGE = CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)  # fmi3LogMessageCallback


def _getset(kind: str) -> tuple:
    if kind == "Binary":  # value sizes beside the values: fmi3GetBinary(instance, vrs, nvr, sizes, values, n)
        return (Instance, VR, c_size_t, POINTER(c_size_t), POINTER(c_void_p), c_size_t)
    return (Instance, VR, c_size_t, POINTER(CTYPES[kind]), c_size_t)


SIGNATURES: dict[str, tuple] = {
    "fmi3InstantiateCoSimulation": (
        c_char_p,
        c_char_p,
        c_char_p,
        c_bool,
        c_bool,
        c_bool,
        c_bool,
        VR,
        c_size_t,
        c_void_p,
        LOG_MESSAGE,
        c_void_p,
    ),  # fmt: skip
    "fmi3FreeInstance": (Instance,),
    "fmi3EnterInitializationMode": (Instance, c_bool, c_double, c_double, c_bool, c_double),
    "fmi3ExitInitializationMode": (Instance,),
    "fmi3Terminate": (Instance,),
    **{f"fmi3Get{TYPES[k]}": _getset(k) for k in TYPES},
    **{f"fmi3Set{TYPES[k]}": _getset(k) for k in TYPES},
    "fmi3GetFMUState": (Instance, POINTER(c_void_p)),
    "fmi3SetFMUState": (Instance, c_void_p),
    "fmi3FreeFMUState": (Instance, POINTER(c_void_p)),
    "fmi3DoStep": (
        Instance,
        c_double,
        c_double,
        c_bool,
        POINTER(c_bool),
        POINTER(c_bool),
        POINTER(c_bool),
        POINTER(c_double),
    ),  # fmt: skip
}
RESTYPES = {"fmi3InstantiateCoSimulation": c_void_p, "fmi3FreeInstance": None}
HOT = ("fmi3DoStep", *(f"fmi3{op}{TYPES[k]}" for op in ("Get", "Set") for k in TYPES))
"""The functions :attr:`FmiLibrary.bare` has without argument types (see :mod:`orchestrator.fmi2`)."""
REQUIRED = ("fmi3InstantiateCoSimulation", "fmi3FreeInstance", "fmi3EnterInitializationMode",
            "fmi3ExitInitializationMode", "fmi3Terminate", "fmi3GetFloat64", "fmi3SetFloat64",
            "fmi3DoStep")  # fmt: skip


class Fmi3Library(FmiLibrary):
    """The FMI 3.0 functions of one loaded library, named without the prefix (``lib.GetFloat64(...)``)."""

    SIGNATURES = SIGNATURES
    RESTYPES = RESTYPES
    REQUIRED = REQUIRED
    HOT = HOT
    PREFIX = "fmi3"


def library_path(unzip_dir: str | Path, model_identifier: str) -> Path:
    """``binaries/<platformTuple>/<modelIdentifier><ext>`` of an extracted FMU (FMI 3.0 section 2.5.1.1:
    ``x86_64-linux``, not FMI 2.0's ``linux64``)."""
    return Path(unzip_dir) / "binaries" / fmpy.platform_tuple / (model_identifier + fmpy.sharedLibraryExtension)


def _log(env, status, category, message) -> None:
    fmi2.dispatch(env, status, category, message)


LOGGER = LOG_MESSAGE(_log)
"""The one log callback of every FMI 3.0 instance: messages are routed by the instance environment (the key
of :func:`orchestrator.fmi2.register_sink`)."""


def instantiate(lib: Fmi3Library, name: str, token: str, resources: Path, key: int, logging_on: bool) -> int | None:
    """fmi3InstantiateCoSimulation without event mode, early return or intermediate variables; the
    instance handle, or None."""
    location = str(resources) + os.sep if resources.is_dir() else None
    return lib.InstantiateCoSimulation(name.encode(), token.encode(), location.encode() if location else None,
                                       False, logging_on, False, False, None, 0, key, LOGGER, None)  # fmt: skip


__all__ = ["CTYPES", "TYPES", "Fmi3Library", "LibraryError", "instantiate", "library_path"]
