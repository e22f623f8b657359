"""Weighted least squares in log space, the covariance of the fitted constants, and which
constants the data can pin down.

Residuals r_i = (model_i - data_i)/s_i with s_i the data's uncertainty column (known: the
covariance is (J^T J)^-1), or s_i = 1 (``absolute`` noise) or |data_i| (``relative`` noise)
times a factor estimated from the residuals (covariance s^2 (J^T J)^-1, s^2 = sum r^2/(n - p)).
J is the Jacobian of r with respect to x = ln(constant), by central differences at the
solution; std(constant) = constant std(x) (to first order).

Identifiability, before and after the fit, from the relative-sensitivity Jacobian
S_ij = (d model_i / d ln p_j)/max(|model_i|, 1e-3 max|model|), which does not depend on the
noise:

* a column with rms below :data:`INSENSITIVE` (1 % change moves the predictions by less than
  1e-8 of themselves): the data do not depend on that constant;
* going through the keys in the order given, a key whose normalised column adds a singular value
  below :data:`DEGENERATE` to those of the keys kept so far only repeats their effect (A and k
  at one slope both act through V): it is held at the scene's value and the earlier keys are
  fitted conditional on it;
* after the fit, the same checks at the best fit, then a value on a bound of its range or,
  one key at a time (the loosest first), a relative std above ``max_rel_std`` (default
  :data:`MAX_REL_STD`): the data do not pin it; it is held and the rest fitted again.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from fricoll.core.theory import FloatArray
from fricoll.studies.fit.data import FitData
from fricoll.studies.fit.forward import Forward
from fricoll.studies.fit.keys import FitKey

INSENSITIVE = 1e-6  #: rms relative sensitivity below which the data do not depend on a key
DEGENERATE = 1e-5  #: normalised singular value below which a key repeats the others' effect
MAX_REL_STD = 0.5  #: relative std above which the data do not pin a constant
JACOBIAN_STEP = 1e-4  #: central-difference step in ln(constant)
NOISE_MODELS = ("absolute", "relative")


@dataclass
class KeyResult:
    """What the fit says about one requested key."""

    key: str
    start: float  #: the scene's value
    lower: float
    upper: float
    unit: str
    identifiable: bool = True
    value: float | None = None
    std: float | None = None
    reason: str | None = None  #: why it is not identifiable
    sensitivity_rms: float = math.nan  #: rms of its relative-sensitivity column at the start


@dataclass
class FitOutcome:
    """Everything the report needs (SI units; ``predicted`` and ``residual`` per data row)."""

    keys: list[KeyResult]
    fitted: dict[str, float]  #: the fitted keys and their values
    held: dict[str, float]  #: requested keys held at the scene's value
    predicted: FloatArray
    residual: FloatArray  #: data - model
    sigma: FloatArray  #: the standard uncertainty used for each row
    sigma_source: str
    covariance: FloatArray  #: of the fitted values (linear), in the order of ``fitted``
    correlation: FloatArray
    singular_values: list[float]  #: of the normalised relative-sensitivity Jacobian at the end
    start_singular_values: list[float]  #: of S/sqrt(n) at the start, all requested keys
    chi2: float  #: sum (residual/sigma)^2
    dof: int
    evaluations: int
    wall_time_s: float
    sigma_scale: float | None = None  #: the estimated noise factor (None: given sigma)
    notes: list[str] = field(default_factory=list)


def sensitivity(
    model: Forward, values: dict[str, float], keys: list[str], step: float = JACOBIAN_STEP
) -> tuple[FloatArray, FloatArray]:
    """(predictions, relative-sensitivity Jacobian S) at ``values`` (module docstring)."""
    f0 = model.predict(values)
    scale = np.maximum(np.abs(f0), 1e-3 * float(np.max(np.abs(f0))) or 1.0)
    S = np.empty((f0.size, len(keys)))
    for j, k in enumerate(keys):
        up = dict(values, **{k: values[k] * math.exp(step)})
        dn = dict(values, **{k: values[k] * math.exp(-step)})
        S[:, j] = (model.predict(up) - model.predict(dn)) / (2.0 * step) / scale
    return f0, S


def _normalised_smin(S: FloatArray) -> float:
    norms = np.linalg.norm(S, axis=0)
    return float(np.linalg.svd(S / norms, compute_uv=False)[-1])


def split_identifiable(
    S: FloatArray, keys: list[str]
) -> tuple[list[str], dict[str, tuple[str, list[str]]]]:
    """(keys kept, {key: (why, the kept keys it repeats)}) from the sensitivity matrix."""
    n = max(S.shape[0], 1)
    kept: list[int] = []
    dropped: dict[str, tuple[str, list[str]]] = {}
    for j, k in enumerate(keys):
        rms = float(np.linalg.norm(S[:, j])) / math.sqrt(n)
        if not rms > INSENSITIVE:
            dropped[k] = ("insensitive", [])
            continue
        if kept and _normalised_smin(S[:, [*kept, j]]) < DEGENERATE:
            dropped[k] = ("degenerate", [keys[i] for i in kept])
            continue
        kept.append(j)
    return [keys[i] for i in kept], dropped


def _base_sigma(data: FitData, noise: str) -> tuple[FloatArray, str, bool]:
    """(sigma, description, estimated?)."""
    if data.sigma is not None:
        return data.sigma, f"given: column {data.sigma_column}", False
    if noise == "relative":
        return (
            np.abs(data.value),
            "estimated from the residuals: equal relative uncertainty of every row",
            True,
        )
    return (
        np.ones(data.n),
        "estimated from the residuals: equal uncertainty of every row, in " + data.unit,
        True,
    )


def fit_constants(
    model: Forward,
    data: FitData,
    fit_keys: list[FitKey],
    fixed: dict[str, float] | None = None,
    noise: str = "absolute",
    max_rel_std: float = MAX_REL_STD,
    reasons: dict[str, str] | None = None,
) -> FitOutcome:
    """Fit ``fit_keys`` to ``data`` with ``model`` (module docstring)."""
    from scipy.optimize import least_squares

    if noise not in NOISE_MODELS:
        raise ValueError(f"--noise {noise!r}: allowed {', '.join(NOISE_MODELS)}")
    if not (math.isfinite(max_rel_std) and max_rel_std > 0):
        raise ValueError(f"--max-rel-std {max_rel_std!r}: allowed a number > 0")
    if data.n <= len(fit_keys):
        raise ValueError(
            f"{data.source}: {data.n} rows for {len(fit_keys)} constants: allowed more rows "
            "than constants (the residuals must say something about the noise)"
        )
    t0 = time.perf_counter()
    reasons = reasons or {}
    results = {fk.key: KeyResult(fk.key, fk.start, fk.lower, fk.upper, fk.unit) for fk in fit_keys}
    by_key = {fk.key: fk for fk in fit_keys}
    base = dict(fixed or {})
    start = {fk.key: fk.start for fk in fit_keys}
    sig, sig_source, estimated = _base_sigma(data, noise)
    model = _Counted(model)

    def hold(key: str, why: str) -> None:
        r = results[key]
        r.identifiable, r.value, r.std, r.reason = False, None, None, why

    # identifiability at the start
    keys = [fk.key for fk in fit_keys]
    _, S0 = sensitivity(model, {**base, **start}, keys)
    for j, k in enumerate(keys):
        results[k].sensitivity_rms = float(np.linalg.norm(S0[:, j]) / math.sqrt(data.n))
    active, dropped = split_identifiable(S0, keys)
    sv0 = [float(v) for v in np.linalg.svd(S0 / math.sqrt(data.n), compute_uv=False)]
    for k, (how, partners) in dropped.items():
        hold(k, _reason(k, how, partners, reasons))

    x_best: dict[str, float] = {}
    for _round in range(len(keys) + 1):
        if not active:
            break
        fks = [by_key[k] for k in active]
        lo = np.log([fk.lower for fk in fks])
        hi = np.log([fk.upper for fk in fks])
        x0 = np.log([fk.clip(x_best.get(fk.key, fk.start)) for fk in fks])
        held = {k: start[k] for k in keys if k not in active}

        def values_of(x: FloatArray, ks: list[str] = active, h: dict = held) -> dict[str, float]:
            return {**base, **h, **{k: math.exp(v) for k, v in zip(ks, x, strict=True)}}

        def residuals(x: FloatArray, vf=values_of) -> FloatArray:  # type: ignore[no-untyped-def]
            return (model.predict(vf(x)) - data.value) / sig  # type: ignore[no-any-return]

        sol = least_squares(
            residuals,
            x0,
            bounds=(lo, hi),
            method="trf",
            jac="3-point" if getattr(model.model, "cheap", True) else "2-point",
            x_scale=1.0,
            xtol=1e-12,
            ftol=1e-12,
            gtol=1e-12,
            max_nfev=200 * (len(active) + 1),
        )
        x = np.asarray(sol.x, dtype=float)
        x_best = {k: math.exp(v) for k, v in zip(active, x, strict=True)}
        vals = values_of(x)
        _, S = sensitivity(model, vals, active)
        kept, dropped = split_identifiable(S, active)
        span = hi - lo
        on_bound = [
            k
            for k, xi, a, b, s in zip(active, x, lo, hi, span, strict=True)
            if min(xi - a, b - xi) < 1e-6 * s
        ]
        J = _jacobian(residuals, x)
        dof = data.n - len(active)
        r = residuals(x)
        s2 = float(r @ r) / dof if estimated else 1.0
        cov_x = _inverse(J.T @ J) * s2
        std_x = np.sqrt(np.abs(np.diag(cov_x)))
        loose = [k for k, sx in zip(active, std_x, strict=True) if not sx <= max_rel_std]
        if loose and not (dropped or on_bound):  # hold the loosest only: the rest may tighten
            loose = [active[int(np.argmax(np.where(np.isfinite(std_x), std_x, np.inf)))]]
        elif dropped or on_bound:
            loose = []  # judged again once those are held
        bad = set(dropped) | set(on_bound) | set(loose)
        if not bad:
            break
        for k in active:
            fk = by_key[k]
            unit = "" if fk.unit == "-" else f" {fk.unit}"
            if k in on_bound:
                side = "lower" if x_best[k] < math.sqrt(fk.lower * fk.upper) else "upper"
                hold(
                    k,
                    f"the best fit lies on the {side} bound of its range ({fk.lower:.6g}, "
                    f"{fk.upper:.6g}){unit} ({fk.why_bounds}): the data push it to the edge "
                    "of what the closure allows, where no value is pinned",
                )
            elif k in loose:
                i = active.index(k)
                hold(
                    k,
                    f"relative std {std_x[i]:.3g} > {max_rel_std:g} (--max-rel-std) at the best "
                    f"fit {x_best[k]:.4g}{unit}: the data do not pin its value",
                )
            elif k in dropped:
                why = _reason(k, dropped[k][0], dropped[k][1], reasons)
                hold(k, f"at the best fit {x_best[k]:.4g}{unit}: {why}")
        active = [k for k in kept if k not in bad]
    else:  # pragma: no cover - each round removes at least one key
        raise RuntimeError("the identifiability loop did not settle")

    held = {k: start[k] for k in keys if not results[k].identifiable}
    if active:
        vals = values_of(x)
        values = np.exp(x)
        cov = cov_x * np.outer(values, values)
        std = values * std_x
        for k, v, sd in zip(active, values, std, strict=True):
            results[k].value, results[k].std = float(v), float(sd)
        d = np.sqrt(np.diag(cov))
        corr = cov / np.outer(d, d) if np.all(d > 0) else np.full_like(cov, np.nan)
        sv = list(np.linalg.svd(S / np.linalg.norm(S, axis=0), compute_uv=False))
        fitted = {k: float(v) for k, v in zip(active, values, strict=True)}
    else:
        vals = {**base, **held}
        cov = corr = np.zeros((0, 0))
        sv, fitted, s2 = [], {}, 1.0
        r = (model.predict(vals) - data.value) / sig
        dof = data.n
        if estimated:
            s2 = float(r @ r) / dof
    pred = model.predict(vals)
    scale = math.sqrt(s2) if estimated else None
    used_sigma = sig * (scale if scale is not None else 1.0)
    resid = data.value - pred
    return FitOutcome(
        keys=[results[k] for k in keys],
        fitted=fitted,
        held=held,
        predicted=pred,
        residual=resid,
        sigma=used_sigma,
        sigma_source=sig_source,
        covariance=cov,
        correlation=corr,
        singular_values=[float(v) for v in sv],
        start_singular_values=sv0,
        chi2=float(np.sum((resid / used_sigma) ** 2)),
        dof=int(dof),
        evaluations=model.calls,
        wall_time_s=time.perf_counter() - t0,
        sigma_scale=scale,
    )


class _Counted:
    """A forward model that counts its evaluations (one evaluation: every row once)."""

    def __init__(self, model: Forward):
        self.model = model
        self.calls = 0
        self.description = model.description

    def predict(self, values: dict[str, float]) -> FloatArray:
        self.calls += 1
        return self.model.predict(values)

    def curve(
        self, values: dict[str, float], slope_deg: float, x: FloatArray, depth_m: float = 0.0
    ) -> FloatArray:
        return self.model.curve(values, slope_deg, x, depth_m)


def _jacobian(fun, x: FloatArray, step: float = JACOBIAN_STEP) -> FloatArray:  # type: ignore[no-untyped-def]
    cols = []
    for j in range(x.size):
        e = np.zeros_like(x)
        e[j] = step
        cols.append((fun(x + e) - fun(x - e)) / (2.0 * step))
    return np.column_stack(cols)


def _inverse(M: FloatArray) -> FloatArray:
    try:
        return np.asarray(np.linalg.inv(M), dtype=float)
    except np.linalg.LinAlgError:
        return np.full_like(M, np.inf)


def _reason(key: str, how: str, partners: list[str], reasons: dict[str, str]) -> str:
    extra = reasons.get(key)
    if how == "insensitive":
        base = "the data do not depend on it (relative sensitivity below 1e-6)"
    else:
        base = (
            f"its effect on the data repeats that of {', '.join(partners)} (the relative-"
            "sensitivity Jacobian has a near-zero singular value): only a combination is "
            f"pinned; held at the scene's value, {', '.join(partners)} fitted conditional on it"
        )
    return f"{base}; {extra}" if extra else base
