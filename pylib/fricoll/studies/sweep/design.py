"""The points of a sweep: ``--vary KEY=SPEC`` axes, ``--closure``, and sampled designs.

SPEC, for a grid axis:

``20,24,28``           a list (numbers, or names for a key that holds a name: ``model.closure``)
``20:34:8``            8 values from 20 to 34, both ends included (a linear range)
``log:1e-3:1e-1:5``    5 values from 1e-3 to 1e-1, evenly spaced in log (a log range)

and, for a key of a sampled design (``--samples N``), a distribution:

``uniform:LO:HI``  ``loguniform:LO:HI``  ``normal:MEAN:SD``  ``lognormal:MEDIAN:SIGMA``
(SIGMA of the natural log)  ``triangular:LO:MODE:HI``

The grid is the Cartesian product of its axes, in the order given; a sampled design draws N
Latin-hypercube points (scipy.stats.qmc, ``--seed``) of its distributions, repeated for every
point of the grid axes (so ``--closure both --samples 50`` is 100 runs).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass
from typing import Any

from fricoll.core import scene as _scene
from fricoll.core.scene import CLOSURES, GRANULAR_CLOSURES, Scene

MAX_POINTS = 20000  #: more points than this is a typing error, not a study
MAX_AXIS = 2000  #: values on one range axis
DISTRIBUTIONS = {  # name -> the parameters it takes
    "uniform": ("LO", "HI"),
    "loguniform": ("LO", "HI"),
    "normal": ("MEAN", "SD"),
    "lognormal": ("MEDIAN", "SIGMA"),
    "triangular": ("LO", "MODE", "HI"),
}
CLOSURE_KEY = "model.closure"


class DesignError(ValueError):
    """A ``--vary`` / ``--closure`` / ``--samples`` the sweep cannot use (the message says why)."""


@dataclass(frozen=True)
class Axis:
    """One varied key: the grid values, or a distribution of a sampled design."""

    key: str  #: dotted scene key, e.g. ``channel.slope``
    values: tuple[Any, ...] = ()  #: grid values (empty for a distribution)
    distribution: str | None = None  #: uniform, loguniform, normal, lognormal, triangular
    parameters: tuple[float, ...] = ()

    @property
    def sampled(self) -> bool:
        return self.distribution is not None


def scene_keys(scene: Scene) -> dict[str, type]:
    """Every dotted key a scene can hold, with the type its values take."""
    out: dict[str, type] = {}
    for table, cls in _scene._CLASSES.items():
        for f in dataclasses.fields(cls):
            out[f"{table}.{f.name}"] = _value_type(f.type)
    return out


def _value_type(annotation: Any) -> type:
    text = str(annotation)
    if "str" in text:
        return str
    if "bool" in text:
        return bool
    if "int" in text and "float" not in text:
        return int
    if "tuple" in text:
        return tuple
    return float


def parse_vary(text: str, scene: Scene) -> Axis:
    """``KEY=SPEC`` as an :class:`Axis`; raises :class:`DesignError` naming what is wrong."""
    key, eq, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not eq or not key or not spec:
        raise DesignError(
            f"--vary {text!r}: allowed KEY=SPEC, e.g. channel.slope=20:34:8 or "
            "channel.depth=0.02,0.04 (see fricoll sweep --help)"
        )
    keys = scene_keys(scene)
    if key not in keys or key == "name":
        tables = ", ".join(_scene.TABLES)
        raise DesignError(
            f"--vary {key}: not a scene key; allowed 'table.key' with a table of {tables} "
            f"and a key of that table (docs/scenes.md), e.g. channel.slope, model.A"
        )
    kind = keys[key]
    if kind in (tuple, bool):
        raise DesignError(
            f"--vary {key}: a {'surveyed section' if kind is tuple else 'true/false'} key "
            "cannot be swept here; make one scene per value"
        )
    head = spec.split(":", 1)[0].strip().lower()
    if head in DISTRIBUTIONS:
        return _distribution(key, head, spec, kind)
    if head == "log":
        values = _log_range(key, spec)
    elif ":" in spec:
        values = _linear_range(key, spec)
    else:
        values = tuple(_list(key, spec, kind))
    if kind is int:
        values = tuple(_as_int(key, v) for v in values)
    return Axis(key=key, values=values)


def _number(key: str, text: str, what: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise DesignError(f"--vary {key}: {what} {text!r} is not a number") from None
    if not math.isfinite(x):
        raise DesignError(f"--vary {key}: {what} {text!r}: allowed a finite number")
    return x


def _count(key: str, text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise DesignError(f"--vary {key}: count {text!r}: allowed an integer >= 2") from None
    if not 2 <= n <= MAX_AXIS:
        raise DesignError(
            f"--vary {key}: count {n}: allowed 2 to {MAX_AXIS} (both ends are included)"
        )
    return n


def _linear_range(key: str, spec: str) -> tuple[float, ...]:
    parts = spec.split(":")
    if len(parts) != 3:
        raise DesignError(
            f"--vary {key}={spec}: a range is START:STOP:COUNT (e.g. 20:34:8, both ends included)"
        )
    a, b = _number(key, parts[0], "start"), _number(key, parts[1], "stop")
    n = _count(key, parts[2])
    return tuple(_clean(a + (b - a) * i / (n - 1)) for i in range(n))


def _log_range(key: str, spec: str) -> tuple[float, ...]:
    parts = spec.split(":")
    if len(parts) != 4:
        raise DesignError(
            f"--vary {key}={spec}: a log range is log:START:STOP:COUNT (e.g. log:1e-3:1e-1:5)"
        )
    a, b = _number(key, parts[1], "start"), _number(key, parts[2], "stop")
    if a <= 0 or b <= 0:
        raise DesignError(f"--vary {key}={spec}: a log range needs START and STOP > 0")
    n = _count(key, parts[3])
    la, lb = math.log(a), math.log(b)
    return tuple(_clean(math.exp(la + (lb - la) * i / (n - 1))) for i in range(n))


def _clean(x: float) -> float:
    """Round-off of a range value removed (20:34:8 gives 22.0, not 21.999999999999996)."""
    return float(f"{x:.12g}")


def _list(key: str, spec: str, kind: type) -> list[Any]:
    items = [s.strip() for s in spec.split(",")]
    if any(not s for s in items):
        raise DesignError(f"--vary {key}={spec}: an empty item in the list")
    if kind is str:
        return items
    return [_number(key, s, "value") for s in items]


def _as_int(key: str, v: float) -> int:
    if float(v) != round(float(v)):
        raise DesignError(f"--vary {key}: {v:g} is not an integer ({key} counts cells)")
    return round(float(v))


def _distribution(key: str, name: str, spec: str, kind: type) -> Axis:
    if kind is not float:
        raise DesignError(f"--vary {key}={spec}: only a real-valued key can be sampled")
    names = DISTRIBUTIONS[name]
    parts = spec.split(":")[1:]
    if len(parts) != len(names):
        raise DesignError(f"--vary {key}={spec}: allowed {name}:{':'.join(names)}")
    p = tuple(_number(key, s, n) for s, n in zip(parts, names, strict=True))
    checks = {  # name -> (holds, what must hold)
        "uniform": (lambda: p[0] < p[1], "LO < HI"),
        "loguniform": (lambda: 0 < p[0] < p[1], "0 < LO < HI"),
        "normal": (lambda: p[1] > 0, "SD > 0"),
        "lognormal": (lambda: p[0] > 0 and p[1] > 0, "MEDIAN > 0 and SIGMA > 0"),
        "triangular": (lambda: p[0] <= p[1] <= p[2] and p[0] < p[2], "LO <= MODE <= HI, LO < HI"),
    }
    holds, need = checks[name]
    if not holds():
        raise DesignError(f"--vary {key}={spec}: allowed {need}")
    return Axis(key=key, distribution=name, parameters=p)


def closure_axis(spec: str) -> Axis:
    """``--closure``: ``both`` (the two granular closures) or a comma list of closures."""
    names = (
        list(GRANULAR_CLOSURES)
        if spec.strip() == "both"
        else [s.strip() for s in spec.split(",") if s.strip()]
    )
    bad = [n for n in names if n not in CLOSURES]
    if not names or bad:
        raise DesignError(
            f"--closure {spec}: allowed 'both' or a comma list of {', '.join(CLOSURES)}"
        )
    return Axis(key=CLOSURE_KEY, values=tuple(dict.fromkeys(names)))


@dataclass(frozen=True)
class Design:
    """The axes of a sweep and the points they make."""

    axes: tuple[Axis, ...]
    samples: int = 0
    seed: int = 0

    @property
    def keys(self) -> list[str]:
        return [a.key for a in self.axes]

    @property
    def sampled_keys(self) -> list[str]:
        return [a.key for a in self.axes if a.sampled]

    def points(self) -> list[dict[str, Any]]:
        """Every point as {dotted key: value}, in the order of the axes."""
        grid = [a for a in self.axes if not a.sampled]
        combos = list(itertools.product(*(a.values for a in grid)))
        samples = self._samples()
        out: list[dict[str, Any]] = []
        for combo in combos:
            base = dict(zip((a.key for a in grid), combo, strict=True))
            for s in samples or [{}]:
                point = {**base, **s}
                out.append({a.key: point[a.key] for a in self.axes})
        return out

    def _samples(self) -> list[dict[str, float]]:
        sampled = [a for a in self.axes if a.sampled]
        if not sampled:
            return []
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(sampled), seed=self.seed).random(self.samples)
        return [{a.key: _clean(_ppf(a, float(row[j]))) for j, a in enumerate(sampled)} for row in u]


def _ppf(a: Axis, u: float) -> float:
    """The distribution's quantile at ``u`` in (0, 1)."""
    from scipy import stats

    p = a.parameters
    if a.distribution == "uniform":
        return p[0] + (p[1] - p[0]) * u
    if a.distribution == "loguniform":
        return math.exp(math.log(p[0]) + (math.log(p[1]) - math.log(p[0])) * u)
    if a.distribution == "normal":
        return float(stats.norm.ppf(u, loc=p[0], scale=p[1]))
    if a.distribution == "lognormal":
        return float(p[0] * math.exp(p[1] * stats.norm.ppf(u)))
    c = (p[1] - p[0]) / (p[2] - p[0])
    return float(stats.triang.ppf(u, c, loc=p[0], scale=p[2] - p[0]))


def make_design(
    scene: Scene,
    vary: list[str],
    closure: str | None = None,
    samples: int | None = None,
    seed: int = 0,
) -> Design:
    """The design of ``fricoll sweep``'s options; raises :class:`DesignError`."""
    axes = [parse_vary(v, scene) for v in vary]
    if closure is not None:
        axes.append(closure_axis(closure))
    seen: set[str] = set()
    for a in axes:
        if a.key in seen:
            raise DesignError(f"--vary {a.key}: given twice (one axis per key)")
        seen.add(a.key)
    if not axes:
        raise DesignError("fricoll sweep: nothing to vary; give --vary KEY=SPEC (or --closure)")
    sampled = [a for a in axes if a.sampled]
    if samples is None:
        if sampled:
            raise DesignError(
                f"--vary {sampled[0].key}={sampled[0].distribution}:...: a distribution needs "
                "--samples N (the size of the sampled design)"
            )
        samples = 0
    else:
        if not 2 <= samples <= MAX_POINTS:
            raise DesignError(f"--samples {samples}: allowed 2 to {MAX_POINTS}")
        if not sampled:
            raise DesignError(
                f"--samples {samples}: no --vary KEY=DIST to sample (e.g. model.A=uniform:0.5:1.5)"
            )
    n = samples or 1
    for a in axes:
        if not a.sampled:
            n *= len(a.values)
    if n > MAX_POINTS:
        raise DesignError(f"fricoll sweep: {n} points: allowed at most {MAX_POINTS}")
    return Design(axes=tuple(axes), samples=samples, seed=seed)
