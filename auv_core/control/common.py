"""Building blocks shared by the sampled-data controllers: names, sat(), clipping, angle wrapping, the
exactly discretised first-order derivative filter, a bank of discrete PID channels, thrust limiting with
reaction-torque compensation, and parameter specifications with validation (docs/MODEL.md section 7).

Sampled-data semantics (``docs/CONTROLLERS.md``): a controller samples its inputs at t_n, its output is
available at once (direct feedthrough) and held until t_{n+1}; committing the step of size h updates
integrators forward-Euler, x_{n+1} = x_n + h * rate_n, and moves the filters to the sample at t_n.
Scalar ``math`` on lists and tuples: no numpy, these run every sample.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..names import AXES, COORDINATES
from ..params import PARAMETER_BOUNDS, PARAMETER_DOC, ParameterError, VehicleParams, vehicle_preset
from ..plant import clip
from ..reaction_torque import reaction_torque

__all__ = [
    "AXES",
    "COORDINATES",
    "MEASURED",
    "REFERENCE",
    "ParameterSpec",
    "PidBank",
    "clip",
    "coordinate_error",
    "filter_coefficient",
    "limit_thrust",
    "sat",
    "wrap_angle",
]

MEASURED = COORDINATES + AXES
"""The 12 measured inputs, in the order of the ``measured`` argument of every controller."""
REFERENCE = (
    tuple(f"{c}_d" for c in COORDINATES)
    + tuple(f"{c}_d_dot" for c in COORDINATES)
    + tuple(f"{c}_d_ddot" for c in COORDINATES)
)
"""The 18 reference inputs (eta_d, eta_d_dot, eta_d_ddot), in the order of the ``reference`` argument."""


def ordered_inputs(names: set[str]) -> tuple[str, ...]:
    """Input names in declaration order (measured, then reference)."""
    return tuple(n for n in MEASURED + REFERENCE if n in names)


def _rate_inputs(c: str) -> set[str]:
    return {c, f"{c}_d", f"{c}_d_dot"}


_LINEAR_RATES = _rate_inputs("x") | _rate_inputs("y") | _rate_inputs("z")
VIRTUAL_VELOCITY_DEPENDENCIES = {
    # eta_dot_r,k depends on eta_k, eta_dk, eta_dot_dk; then row k of J^-1 (kinematics.body_velocity): R^T
    # for u, v, w (its first row has no phi), the inverse of T for p, q, r.
    "u": _LINEAR_RATES | {"theta", "psi"},
    "v": _LINEAR_RATES | {"phi", "theta", "psi"},
    "w": _LINEAR_RATES | {"phi", "theta", "psi"},
    "p": _rate_inputs("phi") | _rate_inputs("psi") | {"theta"},
    "q": _rate_inputs("theta") | _rate_inputs("psi") | {"phi"},
    "r": _rate_inputs("theta") | _rate_inputs("psi") | {"phi"},
}
"""Inputs each virtual velocity nu_dj = (J^-1 eta_dot_r)_j of a dual-loop controller depends on at the same sample."""

TWO_PI = 2.0 * math.pi
ANGLE = (False, False, False, True, True, True)
"""Which coordinates of eta are angles (their errors and differences are wrapped)."""


def sat(s: float) -> float:
    """Saturation function of paper Eq. 13 (docs/MODEL.md 7.1, 8.6): s for |s| <= 1, sign(s) otherwise.

    NaN passes through (so that a non-finite value is not masked as +-1).
    """
    if s > 1.0:
        return 1.0
    if s < -1.0:
        return -1.0
    return s


def wrap_angle(a: float) -> float:
    """The angle a wrapped to (-pi, pi] (rad)."""
    r = math.remainder(a, TWO_PI)
    return math.pi if r == -math.pi else r


def coordinate_error(a: Sequence[float], b: Sequence[float]) -> list[float]:
    """a - b for the six coordinates of eta (the first six values of each), angle differences wrapped to
    (-pi, pi]: the position loops' errors."""
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2], wrap_angle(a[3] - b[3]), wrap_angle(a[4] - b[4]),
            wrap_angle(a[5] - b[5])]  # fmt: skip


def filter_coefficient(h: float, time_constant: float) -> float:
    """Pole a = exp(-h/T) of the first-order low pass y_n = a y_{n-1} + (1 - a) x_n; 0 (no filter) for T = 0.

    The exact (step-invariant) discretisation of 1/(T s + 1): the response to a unit step in x that starts
    at sample 1 is 1 - exp(-t_n/T) at the samples.
    """
    return math.exp(-h / time_constant) if time_constant > 0.0 else 0.0


def limit_thrust(
    tau: list[float], model: VehicleParams, compensate: bool, flags: bool = True
) -> tuple[tuple[float, ...], tuple[bool, ...] | None, float]:
    """Clip a commanded thrust vector to +-tau_max, with optional static reaction-torque compensation.

    docs/MODEL.md section 3 and 7.1: tau_u is clipped first, the controller's model of the reaction torque
    T^_f = reaction_torque(clip(tau_u), tau_p) is subtracted from tau_p, and then every component is
    clipped. Returns (clipped thrust, which components were clipped (None unless ``flags``: only anti-windup
    asks), T^_f (0 when not compensating)). ``tau`` is modified in place.
    """
    limit = model.tau_max
    t_f = 0.0
    if compensate:
        t_f = reaction_torque(clip(tau[0], limit), tau[3], model)
        tau[3] -= t_f
    out = tuple([clip(t, limit) for t in tau])  # a list comprehension: a generator costs twice as much here
    return out, tuple([o != t for o, t in zip(out, tau, strict=True)]) if flags else None, t_f


class SampledController:
    """What the controller cores share: the sample that :meth:`output` computes and :meth:`commit` consumes.

    ``output`` stores its intermediates in ``_sample`` (and changes no state); ``commit`` takes them with
    :meth:`_take_sample` and advances the state. So an output can be computed any number of times at a
    communication point, and the state moves exactly once per step.
    """

    _sample: tuple | None = None  # a named record of the core's own (DlismcSample, ...)

    def _configure(self, specs: Sequence[ParameterSpec], parameters: Mapping[str, Any], owner: str) -> dict:
        """Validate a parameter set and keep what every core keeps: the set, the vehicle model and the
        anti-windup and compensation options; return the validated set."""
        p = validate_parameters(specs, parameters, owner)
        self.parameters = p
        self.model = model_from_parameters(p, owner)
        self.anti_windup = p["anti_windup"]
        self.compensate = p["compensate_reaction_torque"]
        return p

    @property
    def pending(self) -> bool:
        """Whether a sample computed by :meth:`output` awaits :meth:`commit`."""
        return self._sample is not None

    @property
    def virtual_velocity(self) -> list[float]:
        """nu_d (clipped) of the last sample passed to :meth:`output` (dual-loop controllers)."""
        nu_d = getattr(self._sample, "nu_d", None)
        if nu_d is None:
            raise RuntimeError("no sample with a virtual velocity: call output() of a dual-loop controller first")
        return nu_d

    def _take_sample(self) -> tuple:
        sample = self._sample
        if sample is None:
            raise RuntimeError("commit() without a sample: call output() at this communication point first")
        self._sample = None
        return sample


class PidBank:
    """n discrete PID channels, u_n = Kp e_n + I_n - Kd y_n (docs/MODEL.md 7.2, 7.3).

    ``I`` is the integral term itself (Ki already applied), advanced forward-Euler by the committed step,
    I_{n+1} = I_n + h Ki e_n, I_0 = 0; so a gain changed during a run acts on future errors only
    (bumpless). The derivative acts on the measurement, not the error (no kick on reference steps):
    y_n is the first-order filtered finite difference of the measurement m,
    y_n = a y_{n-1} + (1 - a) (m_n - m_{n-1}) / h_{n-1}, a = exp(-h_{n-1}/T), and y_0 = 0. Differences of
    angle channels are wrapped to (-pi, pi].
    """

    def __init__(
        self, kp: Sequence[float], ki: Sequence[float], kd: Sequence[float], angle: Sequence[bool] | None = None
    ) -> None:
        self.kp = tuple(kp)
        self.ki = tuple(ki)
        self.kd = tuple(kd)
        self.n = len(self.kp)
        self.angle = tuple(angle) if angle is not None else (False,) * self.n
        self.reset()

    @classmethod
    def from_parameters(
        cls, p: Mapping[str, Any], channels: Sequence[str], angle: Sequence[bool] | None = None
    ) -> PidBank:
        """The bank of gains ``Kp_<c>``, ``Ki_<c>``, ``Kd_<c>`` of the channels c in a parameter set."""
        return cls([p[f"Kp_{c}"] for c in channels], [p[f"Ki_{c}"] for c in channels],
                   [p[f"Kd_{c}"] for c in channels], angle)  # fmt: skip

    def reset(self) -> None:
        n = self.n
        self.integral = [0.0] * n
        self.previous = [0.0] * n  # the measurement at the last committed sample
        self.derivative = [0.0] * n  # its filtered derivative y at that sample

    def derivative_estimate(self, measurement: Sequence[float], h_prev: float, a: float) -> list[float]:
        """Filtered derivative y_n of the measurement at this sample (h_prev = 0: the first sample, y = 0)."""
        if h_prev <= 0.0:
            return [0.0] * self.n
        b = (1.0 - a) / h_prev
        prev, y, angle = self.previous, self.derivative, self.angle
        out = []
        for k in range(self.n):
            dm = measurement[k] - prev[k]
            if angle[k]:
                dm = wrap_angle(dm)
            out.append(a * y[k] + b * dm)
        return out

    def evaluate(self, error: Sequence[float], derivative: Sequence[float]) -> list[float]:
        """u_n = Kp e_n + I_n - Kd y_n for this sample's error and filtered measurement derivative."""
        kp, kd, integral = self.kp, self.kd, self.integral
        return [kp[k] * error[k] + integral[k] - kd[k] * derivative[k] for k in range(self.n)]

    def commit(
        self,
        h: float,
        error: Sequence[float],
        measurement: Sequence[float],
        derivative: Sequence[float],
        frozen: Sequence[bool] | None = None,
    ) -> None:
        """Advance over a step h from the sample (error, measurement, derivative); frozen channels keep I."""
        ki, integral = self.ki, self.integral
        for k in range(self.n):
            if frozen is None or not frozen[k]:
                integral[k] += h * ki[k] * error[k]
        self.previous = list(measurement)
        self.derivative = list(derivative)

    def get_state(self) -> dict[str, list[float]]:
        return {"integral": list(self.integral), "previous": list(self.previous), "derivative": list(self.derivative)}

    def set_state(self, state: Mapping[str, Sequence[float]]) -> None:
        self.integral = [float(v) for v in state["integral"]]
        self.previous = [float(v) for v in state["previous"]]
        self.derivative = [float(v) for v in state["derivative"]]


# ------------------------------------------------------------------------------------------ parameters
@dataclass(frozen=True)
class ParameterSpec:
    """One controller parameter: its FMU name, type, rule, whether it may change during a run, and doc.

    ``rule`` is one of ``any`` (finite), ``nonzero``, ``nonnegative``, ``positive`` for Reals; Booleans and
    the vehicle model's parameters (validated by :meth:`VehicleParams.validate`) use ``bool`` / ``model``.
    """

    name: str
    kind: type
    rule: str
    tunable: bool
    description: str

    @property
    def bounds(self) -> tuple[Any, Any]:
        """(min, max) that every value the rule accepts lies in (None: unbounded), for FMU tools to warn
        before a run; ``positive`` gives min 0 although 0 itself is refused."""
        if self.rule == "model":
            return PARAMETER_BOUNDS.get(self.name, (None, None))
        return (0.0, None) if self.rule in ("positive", "nonnegative") else (None, None)


def gain(name: str, rule: str, description: str) -> ParameterSpec:
    return ParameterSpec(name, float, rule, True, description)


def option(name: str, kind: type, rule: str, description: str, tunable: bool = False) -> ParameterSpec:
    return ParameterSpec(name, kind, rule, tunable, description)


MODEL_DOC = {
    name: (
        "thruster limit every output is clipped to (N on u, v, w; N.m on p, q, r)"
        if name == "tau_max"
        else f"controller's model: {doc}"
    )
    for name, doc in PARAMETER_DOC.items()
}
MODEL_TYPES = {"c_cor": int, "reaction_torque_mode": str}


def model_specs(names: Sequence[str]) -> tuple[ParameterSpec, ...]:
    """Specs of the vehicle-model parameters a controller carries (fixed; names as the plant's)."""
    return tuple(ParameterSpec(n, MODEL_TYPES.get(n, float), "model", False, MODEL_DOC[n]) for n in names)


def validate_parameters(specs: Sequence[ParameterSpec], values: Mapping[str, Any], owner: str = "") -> dict[str, Any]:
    """Check a complete parameter set against its specs; return it with every value of its declared type.

    Raises :class:`auv_core.params.ParameterError` naming the first missing, unknown or invalid parameter.
    """
    known = {s.name for s in specs}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ParameterError(unknown[0], values[unknown[0]], "is not a parameter of this controller", owner)
    out: dict[str, Any] = {}
    for spec in specs:
        if spec.name not in values:
            raise ParameterError(spec.name, None, "is missing", owner)
        value = values[spec.name]
        if spec.kind is bool:
            if not isinstance(value, bool):
                raise ParameterError(spec.name, value, "must be a Boolean (true or false)", owner)
        elif spec.kind is float:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(spec.name, value, "must be a number", owner)
            value = float(value)
            if not math.isfinite(value):
                raise ParameterError(spec.name, value, "is not a finite number", owner)
            if spec.rule == "nonzero" and value == 0.0:
                raise ParameterError(spec.name, value, "must be non-zero (it divides the control law)", owner)
            if spec.rule == "nonnegative" and value < 0.0:
                raise ParameterError(spec.name, value, "must be >= 0", owner)
            if spec.rule == "positive" and not value > 0.0:
                raise ParameterError(spec.name, value, "must be > 0", owner)
        elif spec.kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParameterError(spec.name, value, "must be an integer", owner)
        else:
            value = str(value)
        out[spec.name] = value
    return out


def model_from_parameters(values: Mapping[str, Any], owner: str = "") -> VehicleParams:
    """The controller's vehicle model, validated: the model parameters found in ``values`` over the
    ``standin`` vehicle (PID and DLPID carry only the few they use: tau_max and the reaction-torque model).
    """
    base = vehicle_preset("standin")
    return base.replace(**{k: values[k] for k in base.as_dict() if k in values}).validate(owner)


def first_nonfinite(names: Sequence[str], values: Sequence[float]) -> tuple[str, float] | None:
    """The first (name, value) pair whose value is NaN or infinite, or None."""
    for name, value in zip(names, values, strict=False):
        if not math.isfinite(value):
            return name, value
    return None


class NonFiniteInputError(ValueError):
    """A controller input that is NaN or infinite, named with the sample time."""

    def __init__(self, name: str, value: float, time: float) -> None:
        self.name = name
        self.value = value
        self.time = time
        super().__init__(f"input {name} = {value!r} at t = {time:.9g} s is not a finite number")


def check_inputs(
    time: float, measured: Sequence[float], n_measured: int, reference: Sequence[float], n_reference: int
) -> None:
    """Raise :class:`NonFiniteInputError` if one of the inputs a controller uses (the first ``n_measured``
    measured values and the first ``n_reference`` reference values) is NaN or infinite.

    One sum detects it (a NaN or an infinity makes the sum non-finite); the culprit is searched only then.
    """
    total = sum(measured[:n_measured]) + sum(reference[:n_reference])
    if math.isfinite(total):
        return
    bad = first_nonfinite(MEASURED[:n_measured], measured) or first_nonfinite(REFERENCE[:n_reference], reference)
    if bad is None:  # finite values whose sum overflowed: not an error
        return
    raise NonFiniteInputError(bad[0], bad[1], time)
