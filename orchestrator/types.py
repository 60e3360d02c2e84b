"""The FMI variable types: one registry that every module converting, checking or writing a value asks.

In the spirit of libcosim's one ``variable_type``: for each type the name the master presents it under,
how FMI 2.0 and FMI 3.0 get and set it (function family, ctypes element), its range, its SSP name, how it
is written to and read from results, and which connections it may take (:func:`connection`). FMI 3.0
``Float64`` and ``Int32`` are presented under their FMI 2.0 names ``Real`` and ``Integer`` (the same C
types), so that connections, parameters and records treat both versions alike; every other FMI 3.0 type
keeps its own name. FMI 3.0 ``Clock`` is refused by name (:func:`of_fmi3`). See docs/TYPES.md.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

FLOAT32_MAX = float(np.finfo(np.float32).max)


@dataclass(frozen=True)
class FmiType:
    """One FMI variable type as the master handles it."""

    name: str  # as presented: Real, Integer, Float32, Int8 ... UInt64, Boolean, String, Binary, Enumeration
    value: str  # the Python value: "float", "int", "bool", "str", "bytes"
    fmi2: str | None  # the FMI 2.0 function family (fmi2Get<fmi2>), None: not an FMI 2.0 type
    ctype2: Any  # the FMI 2.0 C element type
    fmi3: str  # the FMI 3.0 function family (fmi3Get<fmi3>)
    ctype3: Any  # the FMI 3.0 C element type
    low: float | int | None = None  # the range of an integer type; a float type's finite maximum (as high)
    high: float | int | None = None
    ssp: str = ""  # the SSP 1.0 type of a connector or a parameter value
    dtype: Any = np.float64  # the results column's numpy type
    csv: str | None = None  # the CSV writer's code ("r" a float, "i" an integer, "b" 0/1); None: text

    @property
    def is_float(self) -> bool:
        return self.value == "float"

    @property
    def is_integer(self) -> bool:
        return self.value == "int"

    def ctype(self, fmi3: bool) -> Any:
        return self.ctype3 if fmi3 else self.ctype2

    def family(self, fmi3: bool) -> str:
        """The function family that gets and sets it: ``Real`` (fmi2GetReal), ``Float32`` (fmi3GetFloat32)."""
        return self.fmi3 if fmi3 else self.fmi2

    def check(self, value: Any) -> Any:
        """``value`` as this type holds it; ValueError if it is not of the type or outside its range (never
        wrapped, never rounded to an integer; a float in a Float32 takes the nearest Float32)."""
        if self.value == "float":
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
                raise ValueError(f"{value!r} is not a number")
            try:
                x = float(value)
            except OverflowError:
                raise ValueError(f"{value} is too large for a 64-bit float") from None
            if self.high is not None and math.isfinite(x) and abs(x) > self.high:
                raise ValueError(f"{value!r} is outside the range of {self.article} {self.name} (+-{self.high:.9g})")
            return float(np.float32(x)) if self.name == "Float32" else x
        if self.value == "int":
            if isinstance(value, float | np.floating) and float(value).is_integer():
                value = int(value)
            if isinstance(value, bool) or not isinstance(value, int | np.integer):
                raise ValueError(f"{value!r} is not an integer")
            value = int(value)
            if not self.low <= value <= self.high:
                raise ValueError(f"{value} is outside {self.range_text}")
            return value
        if self.value == "bool":
            return bool(value)
        if self.value == "bytes":
            return bytes.fromhex(value) if isinstance(value, str) else bytes(value)
        return str(value)

    @property
    def range_text(self) -> str:
        bits = {"Integer": "32-bit range of an FMI 2.0 Integer", "Enumeration": "range of an Enumeration"}
        return f"the {bits.get(self.name, f'range of {self.article} {self.name}')} ({self.low} to {self.high})"

    @property
    def article(self) -> str:
        return "an" if self.name[0] in "AEIO" else "a"

    def to_c(self, value: Any) -> Any:
        """A Python value as an element of this type's ctypes buffer; ValueError if it does not fit."""
        value = self.check(value)
        if self.value == "str":
            return value.encode("utf-8")
        if self.value == "bool":
            return 1 if value else 0
        return value

    def from_c(self, raw: Any) -> Any:
        """An element read from a ctypes buffer as the Python value the master hands on."""
        if self.value == "bool":
            return bool(raw)
        if self.value == "str":
            return raw.decode("utf-8", "replace") if raw is not None else ""
        return raw

    def to_row(self, raw: Any) -> Any:
        """An element read from a ctypes buffer as results record it (a Binary as hexadecimal text)."""
        if self.value == "bytes":
            return bytes(raw).hex()
        return self.from_c(raw)

    def parse(self, cell: str) -> Any:
        """A value as results.csv writes it (repr of a float, an integer, 0/1, text) read back."""
        if self.value == "float":
            return float(cell)
        if self.value == "int":
            return int(cell)
        if self.value == "bool":
            if cell not in ("0", "1"):
                raise ValueError(f"{cell!r} is not a Boolean (0 or 1)")
            return cell == "1"
        return cell  # text; a Binary stays hexadecimal text, as the run recorded it


def _int(name: str, ctype, ssp: str = "Integer", dtype=np.int64, fmi2: str | None = None, ctype2=None) -> FmiType:
    bits = ctypes.sizeof(ctype) * 8
    signed = ctype(-1).value < 0
    low, high = (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed else (0, 2**bits - 1)
    fmi3 = {"Integer": "Int32"}.get(name, name)
    return FmiType(name, "int", fmi2, ctype2, fmi3, ctype, low, high, ssp, dtype, "i")


TYPES: dict[str, FmiType] = {
    t.name: t
    for t in (
        FmiType("Real", "float", "Real", ctypes.c_double, "Float64", ctypes.c_double, ssp="Real", csv="r"),
        FmiType(
            "Float32",
            "float",
            None,
            None,
            "Float32",
            ctypes.c_float,
            -FLOAT32_MAX,
            FLOAT32_MAX,
            "Real",
            np.float32,
            "r",
        ),  # fmt: skip
        _int("Integer", ctypes.c_int32, fmi2="Integer", ctype2=ctypes.c_int),
        _int("Int8", ctypes.c_int8),
        _int("UInt8", ctypes.c_uint8),
        _int("Int16", ctypes.c_int16),
        _int("UInt16", ctypes.c_uint16),
        _int("UInt32", ctypes.c_uint32),
        _int("Int64", ctypes.c_int64),
        _int("UInt64", ctypes.c_uint64, dtype=np.uint64),
        # An Enumeration travels as an FMI 2.0 Integer (a C int) and as an FMI 3.0 Int64.
        FmiType(
            "Enumeration",
            "int",
            "Integer",
            ctypes.c_int,
            "Int64",
            ctypes.c_int64,
            -(2**31),
            2**31 - 1,
            "Enumeration",
            np.int64,
            "i",
        ),  # fmt: skip
        FmiType(
            "Boolean", "bool", "Boolean", ctypes.c_int, "Boolean", ctypes.c_bool, ssp="Boolean", dtype=np.bool_, csv="b"
        ),  # fmt: skip
        FmiType("String", "str", "String", ctypes.c_char_p, "String", ctypes.c_char_p, ssp="String", dtype=object),
        FmiType("Binary", "bytes", None, None, "Binary", ctypes.c_void_p, ssp="Binary", dtype=object),
    )
}
"""Every type the master exchanges, by the name it presents it under."""

FMI3_NAMES = {"Float64": "Real", "Int32": "Integer", **{n: n for n in TYPES if n not in ("Real", "Integer")}}
"""FMI 3.0 model description type -> the name the master presents it under."""
FMI2_NAMES = ("Real", "Integer", "Boolean", "String", "Enumeration")
SSP_VALUE_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
"""The SSP 1.0 types a parameter value (.ssv) or a connector (.ssd) is written as."""
RECORDED = frozenset(TYPES)
"""Types results.csv records (a Binary as hexadecimal text; an FMI 3.0 Clock is not a value)."""


def float64_code(name: str) -> str | None:
    """The CSV writer's code of a type whose every value a float64 holds exactly (a row of such columns may
    travel as float64 bytes: Real, Float32, integers up to 32 bits, Boolean), else None (Int64, text)."""
    t = TYPES[name]
    if t.csv is None or (t.value == "int" and max(abs(t.low), t.high) > 2**53):
        return None
    return t.csv


def get(name: str) -> FmiType:
    return TYPES[name]


def of_fmi3(name: str) -> FmiType | None:
    """The type of an FMI 3.0 variable declared ``<name>`` (``Float64`` -> Real); None for Clock (or any
    type the master does not know), which the caller refuses by its name."""
    presented = FMI3_NAMES.get(name)
    return TYPES[presented] if presented else None


ORDER = tuple(TYPES)
"""The order in which an exchange visits the buffers of one component (Real first, as before FMI 3.0)."""


def carrier(name: str, fmi3: bool) -> str:
    """The type whose get and set functions carry a variable of type ``name``: the type itself, but for an
    Enumeration (an FMI 2.0 Integer, an FMI 3.0 Int64). ValueError if the FMI version has no such type."""
    if name == "Enumeration":
        return "Int64" if fmi3 else "Integer"
    t = TYPES.get(name)
    if t is None or t.family(fmi3) is None:
        raise ValueError(f"{name} is not an FMI {'3' if fmi3 else '2'}.0 type the master exchanges")
    return name


def _exact_in(src: FmiType, dst: FmiType) -> bool:
    """Whether every value of ``src`` is a value of ``dst`` (widening, FMI 3.0 section 2.4.7.4)."""
    if src.name == dst.name:
        return True
    if src.value == "int" and dst.value == "int":
        return dst.low <= src.low and src.high <= dst.high and "Enumeration" not in (src.name, dst.name)
    if src.value == "int" and dst.value == "float" and src.name != "Enumeration":
        mantissa = 24 if dst.name == "Float32" else 53
        return max(abs(src.low), src.high) <= 2**mantissa
    if src.value == "float" and dst.value == "float":
        return src.name == "Float32"  # Float32 -> Float64 (Real)
    return False


def connection(src: str, dst: str) -> str | None:
    """What a connection from a ``src`` output to a ``dst`` input is: ``"exact"`` (the same type, or a
    widening every value survives: Float32 -> Real, Int16 -> Integer), ``"narrowing"`` (numbers that may
    not fit: Real -> Float32, Int64 -> Integer, UInt32 -> Integer, Int64 -> Real), which a system
    must ask for and which is then checked at every exchange, or None (never: a String into a number, a
    float into an integer, whose fraction would have to be dropped)."""
    s, d = TYPES[src], TYPES[dst]
    if _exact_in(s, d):
        return "exact"
    if "Enumeration" in (s.name, d.name) or (s.value, d.value) == ("float", "int"):
        return None
    if s.value in ("int", "float") and d.value in ("int", "float"):
        return "narrowing"
    return None


def narrowed(dst: FmiType, value: Any) -> Any:
    """A value of a narrowing connection as ``dst`` takes it; ValueError if it does not fit: out of range
    (never wrapped), or an integer a float cannot hold exactly (never rounded). A float into a Float32 takes
    the nearest Float32, which is what asking for the narrowing means (docs/TYPES.md)."""
    if dst.value == "float" and isinstance(value, int) and float(value) != value:
        raise ValueError(f"{value} has no exact {dst.name} value")
    if dst.name == "Float32" and isinstance(value, int) and int(float(np.float32(value))) != value:
        raise ValueError(f"{value} has no exact Float32 value")
    return dst.check(value)


SETTABLE_FROM = {
    # the SSP value type of a parameter (.ssv, --set) -> the value kinds of the variables it may set
    "Real": {"float"},
    "Integer": {"int", "float"},
    "Boolean": {"bool"},
    "String": {"str", "bytes"},  # a Binary as hexadecimal text; an Enumeration item by name (below)
    "Enumeration": {"int"},
}


def settable(value_type: str, variable_type: str) -> bool:
    """Whether an SSP parameter value of ``value_type`` may set a variable of ``variable_type``."""
    if variable_type == "Enumeration":
        return value_type in ("Integer", "String", "Enumeration")
    if value_type == "Enumeration":
        return variable_type in ("Enumeration", "Integer")
    return TYPES[variable_type].value in SETTABLE_FROM[value_type]


__all__ = ["FMI3_NAMES", "ORDER", "RECORDED", "SSP_VALUE_TYPES", "TYPES", "FmiType", "carrier", "connection", "get",
           "narrowed", "of_fmi3", "settable"]  # fmt: skip
