"""Rider energy: critical power (CP) and W' balance.

Two W' balance models are given for the analysis of power files:

- :func:`w_prime_balance_integral`, the integral model of Skiba et al. (2012), with the
  recovery time constant of Skiba et al. (2012) or of Bartram et al. (2018), see
  :class:`TauModel`;
- :func:`w_prime_balance_differential`, the differential model of Skiba et al. (2015).

Both read the power as held constant over each sample interval (zero-order hold). Which
interval a sample holds is :class:`SampleAlignment`: by default (``START``) sample ``i`` gives
the power on ``[t_i, t_{i+1})`` and the last sample only marks the end of the last interval,
right for the power a simulation or a plan applies from each time on. A FIT power record (and
a GoldenCheetah or sweatpy series) is the mean of the second *before* its time stamp:
``alignment="end"`` reads sample ``i`` as the power on ``(t_{i-1}, t_i]``, the first sample
then only marking the start, so that the balance at ``t_i`` includes what was ridden up to
``t_i`` instead of being read one sample late. Each interval is integrated exactly, so the
results do not depend on the step size for piecewise-constant power, and irregular sampling
needs no resampling.

The integral model's D_CP (from which its tau comes) is :class:`DCPConvention`. By default
(``AFTER_FIRST_DRAW``) it is CP minus the mean power of the time below CP once W' has been
drawn on: the recovery intervals; ``"all-below-cp"`` averages every interval below CP. The
analysts' tools are reproduced exactly by ``d_cp="goldencheetah"`` or ``"sweatpy"`` (and
``convention=`` of the differential model): their D_CP, tau and one-second sums, see
:mod:`pacing.model.wbal_tools`. The default is kept because time below CP with W' still
full (a warm-up, a torque-limited standing start) recovers nothing and says nothing about
recovery, and because the results of earlier versions stay the same. Where no counted
interval is below CP this module warns and uses D_CP = 0 W (the tools take D_CP = CP).

The pedalling limit (the legs' power and torque at a cadence) is in
:mod:`pacing.model.pedalling`.

References
----------
- Skiba, Chidnok, Vanhatalo & Jones (2012), Med. Sci. Sports Exerc. 44(8):1526-1532.
- Skiba, Fulford, Clarke, Vanhatalo & Jones (2015), Eur. J. Appl. Physiol. 115(4):703-713.
- Bartram, Thewlis, Martin & Norton (2018), Int. J. Sports Physiol. Perform. 13(6):724-728.
"""

from __future__ import annotations

import enum
import math
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from pacing._arguments import as_member
from pacing._backend import Numeric, backend
from pacing.model.recurrence import decaying_sum
from pacing.model.samples import check_power_samples
from pacing.model.wbal_tools import (
    Tool,
    check_tool_call,
    tool_differential,
    tool_integral,
    tool_named,
    tool_skiba_tau,
)

__all__ = [
    "DCPConvention",
    "SampleAlignment",
    "TauModel",
    "WPrimeBalance",
    "held_power",
    "w_prime_balance_differential",
    "w_prime_balance_integral",
    "w_prime_rate",
    "w_prime_recovery_tau",
]


class TauModel(enum.Enum):
    """Recovery time constant tau of the integral W' balance model.

    Attributes
    ----------
    SKIBA_2012
        ``tau = 546 exp(-0.01 D_CP) + 316`` [s] (Skiba et al. 2012), fitted on recreationally
        trained subjects.
    BARTRAM_2018
        ``tau = 2287.2 D_CP^-0.688`` [s] (Bartram et al. 2018), fitted on four elite track
        endurance cyclists (R^2 = 0.43); elite riders recover faster.
    """

    SKIBA_2012 = "Skiba et al. 2012"
    BARTRAM_2018 = "Bartram et al. 2018"


class DCPConvention(enum.Enum):
    """Which time below CP the integral model's D_CP averages (see the module's text).

    Attributes
    ----------
    AFTER_FIRST_DRAW
        The time below CP once W' has been drawn on (the recovery intervals); the default.
    ALL_BELOW_CP
        Every interval below CP over the whole ride, as GoldenCheetah and sweatpy do.
    GOLDENCHEETAH
        GoldenCheetah's whole integral (``WPrime.cpp``): a 1 s series read as whole watts,
        its last sample left out, tau rounded down to whole seconds, a rectangle per second.
    SWEATPY
        sweatpy's whole integral (``w_prime_balance``, ``"waterworth"`` and ``"skiba"``):
        every sample of a 1 s series in D_CP and the sum, a rectangle per second.
    """

    AFTER_FIRST_DRAW = "after-first-draw"
    ALL_BELOW_CP = "all-below-cp"
    GOLDENCHEETAH = "goldencheetah"
    SWEATPY = "sweatpy"


class SampleAlignment(enum.Enum):
    """Which interval a power sample holds (see the module's text).

    Attributes
    ----------
    START
        Sample ``i`` is the power on ``[t_i, t_{i+1})`` (the last sample's power is not used);
        the default, right for simulated and planned power.
    END
        Sample ``i`` is the mean power on ``(t_{i-1}, t_i]`` (the first sample's power is not
        used), as a FIT record is: the mean of the second before its time stamp.
    """

    START = "start"
    END = "end"


def held_power(
    power_w: np.ndarray, alignment: SampleAlignment | str = SampleAlignment.START
) -> np.ndarray:
    """Power held over each sample interval [W], one fewer than the samples.

    ``power_w[:-1]`` for ``START`` (sample ``i`` on ``[t_i, t_{i+1})``), ``power_w[1:]``
    for ``END`` (sample ``i`` on ``(t_{i-1}, t_i]``).
    """
    held = SampleAlignment(as_member("held_power", "alignment", SampleAlignment, alignment))
    power_w = np.asarray(power_w, dtype=float)
    return power_w[:-1] if held is SampleAlignment.START else power_w[1:]


def w_prime_recovery_tau(d_cp_w: float, model: TauModel = TauModel.SKIBA_2012) -> float:
    """Time constant of W' reconstitution for the integral model [s].

    Parameters
    ----------
    d_cp_w : float
        D_CP, critical power minus the mean power of the samples below CP [W], >= 0.
    model : TauModel
        Which published fit to use.

    Returns
    -------
    float
        tau [s]. Skiba et al. (2012): ``546 exp(-0.01 D_CP) + 316``, 862 s at D_CP = 0.
        Bartram et al. (2018): ``2287.2 D_CP^-0.688``, infinite at D_CP = 0 (no recovery).
    """
    if not isinstance(model, TauModel):
        raise ValueError(f"model must be a TauModel, got {model!r}")
    d_cp = float(d_cp_w)
    if not (math.isfinite(d_cp) and d_cp >= 0):
        raise ValueError(f"d_cp_w must be a finite number >= 0 W, got {d_cp_w}")
    if model is TauModel.SKIBA_2012:
        return 546.0 * math.exp(-0.01 * d_cp) + 316.0
    if d_cp == 0:
        return math.inf
    return 2287.2 * d_cp**-0.688


@dataclass(frozen=True, eq=False)
class WPrimeBalance:
    """W' balance over a power profile, the result of a W' balance model.

    The arrays are read-only; ``balance_j[0]`` is the starting balance W'0 (less sample 0's
    own second with a tool's convention, which counts it).
    """

    time_s: np.ndarray
    """Sample times [s], those of the power samples."""
    balance_j: np.ndarray
    """W' balance at each sample time [J]; negative where more than W' has been used."""
    model: str
    """Name of the model that produced the balance, with its tau model if any."""
    tau_s: float | None
    """Recovery time constant of the integral model [s]; None for the differential model."""
    cp_w: float
    """Critical power used [W]."""
    w_prime_j: float
    """W' used, the starting balance [J]."""
    d_cp_w: float | None = None
    """D_CP, CP minus the mean power below CP [W], from which tau came; None if not used."""

    def __post_init__(self):
        time_s = np.array(self.time_s, dtype=float)
        balance_j = np.array(self.balance_j, dtype=float)
        if time_s.ndim != 1 or time_s.shape != balance_j.shape:
            raise ValueError(
                f"WPrimeBalance.time_s and balance_j must be 1-D arrays of one length, "
                f"got shapes {time_s.shape} and {balance_j.shape}"
            )
        if time_s.size == 0:
            raise ValueError("WPrimeBalance.time_s must hold at least one sample, got none")
        time_s.setflags(write=False)
        balance_j.setflags(write=False)
        object.__setattr__(self, "time_s", time_s)
        object.__setattr__(self, "balance_j", balance_j)

    @property
    def index_of_minimum(self) -> int:
        """Index of the lowest balance (the first one if it is reached more than once)."""
        return int(np.argmin(self.balance_j))

    @property
    def minimum_j(self) -> float:
        """Lowest W' balance [J]."""
        return float(self.balance_j[self.index_of_minimum])

    @property
    def time_of_minimum_s(self) -> float:
        """Time of the lowest W' balance [s]."""
        return float(self.time_s[self.index_of_minimum])

    @property
    def fraction_used(self) -> float:
        """Largest share of W' used, ``(W'0 - min W'bal) / W'0`` (1.04 means 104 %)."""
        return (self.w_prime_j - self.minimum_j) / self.w_prime_j

    def __repr__(self) -> str:
        return (
            f"WPrimeBalance(model={self.model!r}, {self.time_s.size} samples, "
            f"minimum {self.minimum_j:.0f} J at t = {self.time_of_minimum_s:.1f} s)"
        )


def _check_energy_inputs(
    func: str, time_s: ArrayLike, power_w: ArrayLike, cp_w: float, w_prime_j: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """Validate the inputs of a W' balance model; return float arrays and numbers."""
    time_s = np.asarray(time_s, dtype=float)
    power_w = np.asarray(power_w, dtype=float)
    if time_s.size < 2 and time_s.ndim == 1 and time_s.shape == power_w.shape:
        raise ValueError(f"{func}: at least 2 samples are needed, got {time_s.size}")
    check_power_samples(f"{func}: ", time_s, power_w)
    step = np.diff(time_s)
    cp = float(cp_w)
    if not (math.isfinite(cp) and cp > 0):
        raise ValueError(f"{func}: cp_w must be a finite number > 0 W, got {cp_w}")
    w_prime = float(w_prime_j)
    if not (math.isfinite(w_prime) and w_prime > 0):
        raise ValueError(f"{func}: w_prime_j must be a finite number > 0 J, got {w_prime_j}")
    return time_s, power_w, step, cp, w_prime


def _recovery_d_cp(
    held: np.ndarray, excess: np.ndarray, step: np.ndarray, cp: float, convention: DCPConvention
) -> float | None:
    """D_CP = CP - the time-weighted mean power of the intervals that count; None if none.

    It is written as the time-weighted mean of the shortfalls ``CP - P > 0`` of those
    intervals, which is >= 0 in floating point too; ``CP`` minus the mean power is not: the
    mean of powers all a hair below CP can round above it (to -1.7e-13 W at exactly CP).
    """
    below = held < cp
    if convention is DCPConvention.AFTER_FIRST_DRAW:
        # Below CP with W' still full (a torque-limited standing start, a warm-up) recovers
        # nothing and says nothing about the rider's recovery, so it does not count.
        # (W' drawn before interval i: a sum of terms >= 0, positive once one of them is)
        drawn = excess * step > 0
        below[: int(np.argmax(drawn)) + 1 if drawn.any() else below.size] = False
    if not below.any():
        return None
    shortfall = (cp - held[below]) * step[below]
    return max(float(np.sum(shortfall) / np.sum(step[below])), 0.0)


def w_prime_balance_integral(
    time_s: ArrayLike,
    power_w: ArrayLike,
    cp_w: float,
    w_prime_j: float,
    tau_model: TauModel = TauModel.SKIBA_2012,
    *,
    tau_s: float | None = None,
    d_cp: DCPConvention | str = DCPConvention.AFTER_FIRST_DRAW,
    alignment: SampleAlignment | str | None = None,
) -> WPrimeBalance:
    """W' balance by the integral model (Skiba et al. 2012).

    ``W'bal(t) = W'0 - int_0^t W'exp(u) exp(-(t - u)/tau) du`` with ``W'exp = max(P - CP, 0)``:
    every joule spent above CP is recovered exponentially with time constant tau, at all
    times (also while the rider is above CP). tau comes from D_CP through ``tau_model`` (see
    :func:`w_prime_recovery_tau`), unless ``tau_s`` is given. D_CP is CP minus the mean
    power of the time below CP that ``d_cp`` counts: by default the time below CP once W' has
    been drawn on (the recovery intervals; time below CP with W' still full, such as a
    torque-limited standing start, is left out); ``"all-below-cp"`` counts all of it, as
    GoldenCheetah and sweatpy do (see the module's text). ``"goldencheetah"`` and
    ``"sweatpy"`` compute the whole balance as that tool does instead, on a 1 s series
    (:mod:`pacing.model.wbal_tools`).

    Power is held constant over each sample interval (``alignment``: ``[t_i, t_{i+1})`` by
    default, ``(t_{i-1}, t_i]`` with ``"end"``, for FIT records); the convolution is
    then exact on each interval and is evaluated by its recursive form
    ``S_{i+1} = S_i exp(-h_i/tau) + W'exp_i tau (1 - exp(-h_i/tau))`` in O(n), summed in
    closed form without a Python loop (:func:`pacing.model.recurrence.decaying_sum`). At 1 Hz this
    differs from Skiba's rectangle-rule sum ``sum W'exp(u) exp(-(t - u)/tau)`` by a factor
    ``1 - 1/(2 tau)`` per sample, under 0.2 % for tau > 300 s. The mean power below CP is the
    time-weighted mean over the intervals below CP.

    Parameters
    ----------
    time_s : array_like
        Sample times [s], strictly increasing.
    power_w : array_like
        Power at each sample [W], >= 0; the last sample's power is not used (the first's
        with ``alignment="end"``).
    cp_w : float
        Critical power [W], > 0.
    w_prime_j : float
        W', the starting balance [J], > 0.
    tau_model : TauModel
        Which fit of tau against D_CP to use.
    tau_s : float, optional
        Recovery time constant [s], > 0 (``math.inf`` for no recovery); overrides
        ``tau_model``, e.g. for a rider's own fitted tau.
    d_cp : DCPConvention or str
        ``"after-first-draw"`` (default), ``"all-below-cp"``; ``"goldencheetah"`` (its
        ``WPrime.cpp`` integral) or ``"sweatpy"`` (its ``w_prime_balance``): ``time_s`` at
        1 s steps, sample i the second up to t_i (itself counted, so ``balance_j[0] < W'``
        if it is above CP), Skiba's tau only, no ``alignment``, no warning (D_CP = CP).
    alignment : SampleAlignment or str, optional
        ``"start"`` (default) or ``"end"``.

    Returns
    -------
    WPrimeBalance
        Balance at each sample time, with the tau and D_CP used.

    Warns
    -----
    RuntimeWarning
        If no interval that ``d_cp`` counts is below CP (and ``tau_s`` is not given): D_CP
        is then undefined and D_CP = 0 W is used, its limit, giving tau = 862 s (Skiba) or
        no recovery at all (Bartram).
    """
    func = "w_prime_balance_integral"
    time_s, power_w, step, cp, w_prime = _check_energy_inputs(
        func, time_s, power_w, cp_w, w_prime_j
    )
    if not isinstance(tau_model, TauModel):
        raise ValueError(f"{func}: tau_model must be a TauModel, got {tau_model!r}")
    convention = DCPConvention(as_member(func, "d_cp", DCPConvention, d_cp))
    given = None if tau_s is None else float(tau_s)
    if given is not None and not (given > 0):  # also rejects NaN
        raise ValueError(f"{func}: tau_s must be > 0 s, got {tau_s}")
    if (tool := tool_named(convention.value)) is not None:
        check_tool_call(func, "d_cp", tool, time_s, tau_model is TauModel.SKIBA_2012, alignment)
        d_cp_w, tau = (None, given) if given else tool_skiba_tau(tool, power_w, cp)
        balance = tool_integral(tool, power_w, cp, w_prime, tau)
        model = f"Skiba et al. 2012 integral, as {tool.value}"
        return WPrimeBalance(time_s, balance, model, tau, cp, w_prime, d_cp_w)
    aligned = SampleAlignment(
        as_member(func, "alignment", SampleAlignment, alignment or SampleAlignment.START)
    )
    held = held_power(power_w, aligned)
    excess = np.maximum(held - cp, 0.0)
    d_cp_w = None
    if given is not None:
        tau = given
        model = f"Skiba et al. 2012 integral (tau = {tau:g} s given)"
    else:
        d_cp_w = _recovery_d_cp(held, excess, step, cp, convention)
        tau = w_prime_recovery_tau(d_cp_w or 0.0, tau_model)
        if d_cp_w is None:
            when = " once W' is drawn on" if convention is DCPConvention.AFTER_FIRST_DRAW else ""
            warnings.warn(
                f"{func}: power is never below CP = {cp:g} W{when}, so D_CP "
                f"is undefined; "
                f"using D_CP = 0 W (tau = {tau:g} s, {tau_model.value})",
                RuntimeWarning,
                stacklevel=2,
            )
            d_cp_w = 0.0
        model = f"Skiba et al. 2012 integral (tau: {tau_model.value})"

    if math.isinf(tau):
        exponent = np.zeros_like(step)
        gain = excess * step
    else:
        exponent = -step / tau
        gain = excess * (-tau * np.expm1(exponent))
    spent = decaying_sum(exponent, gain)
    return WPrimeBalance(time_s, w_prime - spent, model, tau, cp, w_prime, d_cp_w)


def w_prime_rate(
    power: Numeric, balance: Numeric, cp: Numeric, w_prime: Numeric, smoothing: float = 0.0
) -> Numeric:
    """Rate of change of W' balance [W], the differential model (Skiba et al. 2015).

    Above CP ``dW/dt = -(P - CP)``; below CP ``dW/dt = (CP - P)(W' - W)/W'``. Writing
    ``d = CP - P`` and ``pos(d) = (d + sqrt(d^2 + eps^2))/2`` (``max(d, 0)`` for
    ``eps = 0``, a smooth one otherwise) this is ``d - pos(d) W/W'``: exact for
    ``smoothing = 0``, differentiable at CP with an error of at most ``eps/2`` W otherwise
    (the optimiser's form, :func:`pacing.model.dynamics.w_prime_rate`). It is affine in the balance,
    which :func:`w_prime_balance_differential` integrates exactly.

    Parameters
    ----------
    power : float, numpy.ndarray or casadi symbol
        Crank power P [W].
    balance : float, numpy.ndarray or casadi symbol
        W' balance W [J].
    cp, w_prime : float or casadi symbol
        Critical power [W] and W' [J], > 0.
    smoothing : float
        eps [W], >= 0.
    """
    xp = backend(power, balance, cp, w_prime)
    deficit = cp - power
    below = 0.5 * (deficit + xp.sqrt(deficit**2 + smoothing**2))
    return deficit - below * balance / w_prime


def w_prime_balance_differential(
    time_s: ArrayLike,
    power_w: ArrayLike,
    cp_w: float,
    w_prime_j: float,
    *,
    alignment: SampleAlignment | str | None = None,
    convention: Tool | str | None = None,
) -> WPrimeBalance:
    """W' balance by the differential model (Skiba et al. 2015).

    Above CP ``dW/dt = -(P - CP)``; at or below CP ``dW/dt = (CP - P)(W'0 - W)/W'0``, so the
    deficit ``W'0 - W`` decays with time constant ``W'0/(CP - P)``: :func:`w_prime_rate`
    with no smoothing. The balance is not clipped: it goes below zero where more than W' is
    spent.

    Power is held constant over each sample interval ``[t_i, t_{i+1})``, on which the rate
    is affine in the balance, ``dW/dt = a + b W`` (``a`` the rate at ``W = 0``, ``b W'``
    its change to ``W = W'``), and is solved exactly: ``W + a h`` where ``b = 0`` (at or
    above CP), else ``W_eq + (W - W_eq) exp(b h)`` with ``W_eq = -a/b`` (W' itself), summed
    in closed form without a Python loop (:func:`pacing.model.recurrence.decaying_sum`). So the
    result does not depend on the step size for piecewise-constant power.

    Parameters
    ----------
    time_s : array_like
        Sample times [s], strictly increasing.
    power_w : array_like
        Power at each sample [W], >= 0; the last sample's power is not used (the first's
        with ``alignment="end"``).
    cp_w : float
        Critical power [W], > 0.
    w_prime_j : float
        W', the starting balance [J], > 0.
    alignment : SampleAlignment or str, optional
        ``"start"`` (default): sample ``i`` holds on ``[t_i, t_{i+1})``; ``"end"``: on
        ``(t_{i-1}, t_i]``, as a FIT record (see the module's text).
    convention : str, optional
        None (default): the exact solution. ``"goldencheetah"`` (``WPrime.cpp``, whole
        watts) or ``"sweatpy"`` (``"froncioni-skiba-clarke"``): that tool's explicit 1 s
        Euler step per sample, ``time_s`` at 1 s steps, sample i the second up to t_i
        (itself counted), no ``alignment`` (:mod:`pacing.model.wbal_tools`).

    Returns
    -------
    WPrimeBalance
        Balance at each sample time (``tau_s`` is None).
    """
    func = "w_prime_balance_differential"
    time_s, power_w, step, cp, w_prime = _check_energy_inputs(
        func, time_s, power_w, cp_w, w_prime_j
    )
    if convention is not None:
        tool = Tool(as_member(func, "convention", Tool, convention))
        check_tool_call(func, "convention", tool, time_s, True, alignment)
        balance = tool_differential(tool, power_w, cp, w_prime)
        model = f"Skiba et al. 2015 differential, as {tool.value}"
        return WPrimeBalance(time_s, balance, model, None, cp, w_prime)
    aligned = SampleAlignment(
        as_member(func, "alignment", SampleAlignment, alignment or SampleAlignment.START)
    )
    held = held_power(power_w, aligned)
    # w_prime_rate's a = CP - P and b W'0 = -max(CP - P, 0), unsmoothed. In the deficit
    # W'0 - W: below CP it decays by exp(b h) (W_eq = -a/b is W'0), at or above CP it grows
    # by -a h.
    a = cp - held
    recovering = a > 0
    deficit = decaying_sum(
        np.where(recovering, a * step * (-1 / w_prime), 0.0), np.where(recovering, 0.0, -a * step)
    )
    balance = w_prime - deficit
    return WPrimeBalance(time_s, balance, "Skiba et al. 2015 differential", None, cp, w_prime)
