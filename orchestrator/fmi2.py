"""The FMI 2.0 co-simulation functions of one FMU library, one to one, as raw ctypes calls.

This module is the only place that calls into an FMU's shared library. Each function returns the FMI
status as the FMU returned it (an ``int``, possibly outside the enumeration) and raises nothing: the
caller (:class:`orchestrator.fmu.FmuInstance`) decides what a status means.

Each function exists twice. ``lib.DoStep`` (and every other name) is a prototype with argument types:
ctypes checks and converts each argument (a Python int handle, a float time), which is safe and what the
lifecycle calls use. ``lib.bare.DoStep`` (only the functions of :data:`HOT`: doStep and the getters and
setters) is the same symbol with no argument types: ctypes converts nothing, so a call costs about a
quarter (0.4 us instead of 1.7 us on this project's reference machine, measured by
``benchmarks/fmi_call_benchmark.py``), but every argument must already be a ctypes object of the exact C
type (a ``c_void_p`` handle, ``c_size_t`` counts, ``c_double`` times, ctypes arrays for pointers): a plain
Python int would be passed as a C ``int`` and a float refused. The master's hot path calls the bare
functions with argument tuples built once (:meth:`orchestrator.fmu.FmuInstance.get_call`, ``set_call``,
``step_call``), without a Python method frame per call.

The library is loaded with :mod:`ctypes` from ``binaries/<platform>/<modelIdentifier><ext>`` of an
extracted archive (the working directory is the library's folder while it loads, as some FMUs resolve
their dependencies from there). Log messages reach Python through fmpy's native logger proxy
(:func:`fmpy.logging.addLoggerProxy`), which formats the printf-style arguments a ctypes callback cannot
see; that proxy keeps one process-wide Python logger, so this module installs one dispatcher that routes
each message by the instance's ``componentEnvironment`` to the sink registered for it.
"""

from __future__ import annotations

import ctypes
import itertools
import os
import threading
from collections.abc import Callable
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import fmpy
from fmpy.fmi2 import defaultCallbacks as _fmpy_callbacks
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CoSimulation, fmi2True

Component = c_void_p
VR = POINTER(c_uint)
REAL, INTEGER, BOOLEAN = c_double, c_int, c_int  # fmi2Real, fmi2Integer, fmi2Boolean (an int)
STRING = c_char_p
STATUS_KINDS = {"doStepStatus": 0, "pendingStatus": 1, "lastSuccessfulTime": 2, "terminated": 3}

# name: (argument types); every function returns fmi2Status (c_int) unless listed in RESTYPES.
SIGNATURES: dict[str, tuple] = {
    "fmi2Instantiate": (c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int),
    "fmi2FreeInstance": (Component,),
    "fmi2SetDebugLogging": (Component, c_int, c_size_t, POINTER(c_char_p)),
    "fmi2SetupExperiment": (Component, c_int, c_double, c_double, c_int, c_double),
    "fmi2EnterInitializationMode": (Component,),
    "fmi2ExitInitializationMode": (Component,),
    "fmi2Terminate": (Component,),
    "fmi2Reset": (Component,),
    "fmi2GetReal": (Component, VR, c_size_t, POINTER(REAL)),
    "fmi2GetInteger": (Component, VR, c_size_t, POINTER(INTEGER)),
    "fmi2GetBoolean": (Component, VR, c_size_t, POINTER(BOOLEAN)),
    "fmi2GetString": (Component, VR, c_size_t, POINTER(STRING)),
    "fmi2SetReal": (Component, VR, c_size_t, POINTER(REAL)),
    "fmi2SetInteger": (Component, VR, c_size_t, POINTER(INTEGER)),
    "fmi2SetBoolean": (Component, VR, c_size_t, POINTER(BOOLEAN)),
    "fmi2SetString": (Component, VR, c_size_t, POINTER(STRING)),
    "fmi2GetFMUstate": (Component, POINTER(c_void_p)),
    "fmi2SetFMUstate": (Component, c_void_p),
    "fmi2FreeFMUstate": (Component, POINTER(c_void_p)),
    "fmi2DoStep": (Component, c_double, c_double, c_int),
    "fmi2GetBooleanStatus": (Component, c_int, POINTER(c_int)),
    "fmi2GetRealStatus": (Component, c_int, POINTER(c_double)),
}
RESTYPES = {"fmi2Instantiate": c_void_p, "fmi2FreeInstance": None}
HOT = ("fmi2DoStep", *(f"fmi2{op}{kind}" for op in ("Get", "Set") for kind in ("Real", "Integer", "Boolean", "String")))
"""The functions called at every step, which :attr:`FmiLibrary.bare` has without argument types."""
REQUIRED = ("fmi2Instantiate", "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
            "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2GetReal", "fmi2SetReal", "fmi2DoStep")  # fmt: skip


class LibraryError(OSError):
    """The FMU's shared library cannot be loaded or lacks a required function."""


def library_path(unzip_dir: str | Path, model_identifier: str) -> Path:
    """``binaries/<platform>/<modelIdentifier><ext>`` of an extracted FMU (fmpy's platform names)."""
    return Path(unzip_dir) / "binaries" / fmpy.platform / (model_identifier + fmpy.sharedLibraryExtension)


_load_lock = threading.Lock()


class FmiLibrary:
    """The functions of one loaded library listed in :attr:`SIGNATURES`, as attributes named without the
    prefix (``lib.DoStep(c, t, h, True)``); a function the library lacks is ``None``. Subclasses give the
    tables of one FMI version (:class:`Fmi2Library` here, :class:`orchestrator.fmi3.Fmi3Library`).

    :attr:`bare` holds the functions of :attr:`HOT` again without argument types (module docstring):
    ``lib.bare.GetReal(c_handle, vrs, c_size_t(n), values)``, every argument a ctypes object."""

    SIGNATURES: dict[str, tuple] = {}
    RESTYPES: dict[str, Any] = {}
    REQUIRED: tuple[str, ...] = ()
    HOT: tuple[str, ...] = ()
    PREFIX = ""

    def __init__(self, path: str | Path) -> None:
        path = Path(path)
        with _load_lock:  # the working directory is process-wide
            cwd = os.getcwd()
            try:
                os.chdir(path.parent)
                self.dll = ctypes.CDLL(str(path))
            except OSError as exc:
                raise LibraryError(f"cannot load {path.name}: {exc}") from None
            finally:
                os.chdir(cwd)
        self.path = path
        self.bare = SimpleNamespace()
        # A library that runs Python code in this interpreter (it links libpython, as a Python FMU's does)
        # takes the GIL in every call anyway: its functions are called without releasing it (PYFUNCTYPE),
        # which saves two hand-overs of the GIL per call. Python code still lets other threads (the
        # watchdog) run at its switch interval. Any other library is called with the GIL released.
        self.runs_python = _links_python(self.dll)
        prototype = ctypes.PYFUNCTYPE if self.runs_python else ctypes.CFUNCTYPE
        for name, argtypes in self.SIGNATURES.items():
            short = name[len(self.PREFIX) :]
            try:
                function = getattr(self.dll, name)
            except AttributeError:
                if name in self.REQUIRED:
                    raise LibraryError(f"{path.name} does not export {name}") from None
                setattr(self, short, None)
                if name in self.HOT:
                    setattr(self.bare, short, None)
                continue
            # A prototype of our own over the symbol: argument and result types set here, not on ctypes'
            # shared attribute of the library (another user of the same library keeps its own).
            address = ctypes.cast(function, c_void_p).value
            restype = self.RESTYPES.get(name, c_int)
            setattr(self, short, prototype(restype, *argtypes)(address))
            if name in self.HOT:
                # No argument types (an empty tuple: a cdecl prototype takes any further arguments as they
                # come), so ctypes calls no from_param per argument: see the module docstring.
                setattr(self.bare, short, prototype(restype)(address))

    def unload(self) -> None:
        """Drop this handle on the library (dlclose); the library stays loaded while other handles hold it."""
        if os.name != "nt":
            import _ctypes

            _ctypes.dlclose(self.dll._handle)


def _links_python(dll: ctypes.CDLL) -> bool:
    """Whether a loaded library sees libpython's API (looked up in the library and its dependencies)."""
    return hasattr(dll, "PyGILState_Ensure")


class Fmi2Library(FmiLibrary):
    """The FMI 2.0 functions of one loaded library (``lib.DoStep(c, t, h, True)``)."""

    SIGNATURES = SIGNATURES
    RESTYPES = RESTYPES
    REQUIRED = REQUIRED
    HOT = HOT
    PREFIX = "fmi2"


# ------------------------------------------------------------------------------------------- logging
_sinks: dict[int, Callable[[int, str, str], None]] = {}
_ids = itertools.count(1)


def register_sink(sink: Callable[[int, str, str], None]) -> int:
    """A key for an instance's log messages (status, category, text) to reach ``sink`` through a
    dispatcher (:func:`dispatch`); the FMU gets the key as its environment. Release it with
    :func:`release_callbacks`."""
    key = next(_ids)
    _sinks[key] = sink
    return key


def dispatch(env, status, category, message) -> None:
    """Route one message (bytes as the FMU gave them) to the sink registered under ``env``."""
    sink = _sinks.get(env or 0)
    if sink is None:
        return
    text = message.decode("utf-8", "replace") if message else ""
    sink(int(status), category.decode("utf-8", "replace") if category else "", text)


def _dispatch(env, instance_name, status, category, message) -> None:
    dispatch(env, status, category, message)


_DISPATCHER = fmi2CallbackLoggerTYPE(_dispatch)


def callbacks(sink: Callable[[int, str, str], None]) -> tuple[fmi2CallbackFunctions, int]:
    """Callback functions for one instance whose log messages (status, category, formatted text) go to
    ``sink``; returns them with the environment key to pass to :func:`release_callbacks`."""
    key = register_sink(sink)
    functions = fmi2CallbackFunctions()
    functions.logger = _DISPATCHER
    functions.allocateMemory = _fmpy_callbacks.allocateMemory
    functions.freeMemory = _fmpy_callbacks.freeMemory
    functions.componentEnvironment = key
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(functions))  # formats the message's arguments, then calls _dispatch
    except Exception:  # no native proxy for this platform: messages arrive with their format string
        pass
    return functions, key


def release_callbacks(key: int) -> None:
    _sinks.pop(key, None)


def instantiate(lib: Fmi2Library, name: str, guid: str, resources: str, functions, logging_on: bool) -> int | None:
    """fmi2Instantiate as a co-simulation slave; the component handle, or None."""
    return lib.Instantiate(name.encode(), fmi2CoSimulation, guid.encode(), resources.encode(), byref(functions),
                           0, fmi2True if logging_on else 0)  # fmt: skip
