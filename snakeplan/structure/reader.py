"""The reader of an untrusted file's tables: every value checked by type, size and range.

A :class:`_Reader` fails with one :class:`~snakeplan.errors.InputError` of the form
``FILE: key KEY: reason`` at the first value that is not what a writer produces.
"""

from __future__ import annotations

import math

from ..bounds import check_count
from ..errors import input_error

#: The pose's keys, in order.
POSE = ("x", "y", "theta")
#: What a JSON array is read as: a list (parsed files), or a tuple (data made in memory, as
#: problem_to_dict leaves per-joint boxes).
SEQUENCE = (list, tuple)
#: Families a plan's phases use (planning.PLAN_FAMILIES).
PLAN_FAMILIES = ("kinematic", "dynamic", "kinodynamic")
#: Largest |r| of a stored knot, rest_at or junction (rad) and |rdot| of a knot (rad/s). A
#: joint of a mechanism moves a few radians (the named problems' boxes are |alpha| <= 1.2),
#: 1e3 rad is 160 turns; 1e6 rad/s is 1e3 rad in snakeplan's shortest period (1e-3 s,
#: schema.values.MIN_PERIOD). Within them the cubic, the model's trigonometry and the
#: integrator's initial state are finite (a knot of 1e308 made solve_ivp's y0 infinite).
MAX_ANGLE = 1e3
MAX_RATE = 1e6
#: Largest |bound| of a stored torque box (N m), power bound (W) and work budget (J): the
#: problem schema's own bounds (schema.values), which a file's problem was checked against.
MAX_TORQUE = 1e6
MAX_POWER = 1e9
MAX_WORK = 1e9
#: The effort measures a problem's objective may name (schema.values.EFFORT_KINDS).
EFFORT_KINDS = ("accel", "torque", "work")


class _Reader:
    """Typed access to nested tables; every error names the file and the dotted key."""

    def __init__(self, source):
        self.source = source

    def fail(self, key, reason):
        raise input_error(self.source, key, reason)

    def get(self, tab: dict, name: str, where: str, optional: bool = False):
        key = f"{where}.{name}" if where else name
        if name not in tab:
            if optional:
                return None, key
            self.fail(key, "missing")
        return tab[name], key

    def table(self, tab, name, where="", optional=False) -> dict | None:
        v, key = self.get(tab, name, where, optional)
        if v is None and optional:
            return None
        if not isinstance(v, dict):
            self.fail(key, f"must be a table, got {_kind(v)}")
        return v

    def number(self, tab, name, where="", *, low=None, positive=False, high=None, optional=False, nullable=False):
        v, key = self.get(tab, name, where, optional)
        if v is None and (optional or nullable):
            return None
        return self.value(v, key, low=low, positive=positive, high=high)

    def value(self, v, key, *, low=None, positive=False, high=None) -> float:
        """Check that ``v`` is a finite number within its bounds and return it as a float.

        ``high``: at most ``high`` (``low`` or ``positive`` also given) or in magnitude.
        """
        if not _is_number(v):
            self.fail(key, f"must be a number, got {_kind(v)}")
        if not _finite(v):
            self.fail(key, f"must be a finite number, got {_kind(v)}")
        if positive and not v > 0:
            self.fail(key, f"must be > 0, got {v!r}")
        if low is not None and v < low:
            self.fail(key, f"must be >= {low}, got {v!r}")
        if high is not None and (v > high if low is not None or positive else abs(v) > high):
            bound = f"<= {high:g}" if low is not None or positive else f"within +-{high:g}"
            self.fail(key, f"must be {bound} (snakeplan's bound on this value), got {v!r}")
        return float(v)

    def integer(self, tab, name, where="", *, low=0, high, optional=False) -> int | None:
        v, key = self.get(tab, name, where, optional)
        if v is None and optional:
            return None
        if isinstance(v, float) and not _finite(v):
            self.fail(key, f"must be an integer, got {v!r}")
        return check_count(v, high, key, self.source, low=low)

    def string(self, tab, name, where="", choices=None, optional=False, nullable=False) -> str | None:
        v, key = self.get(tab, name, where, optional)
        if v is None and (optional or nullable):
            return None
        if not isinstance(v, str):
            self.fail(key, f"must be a string, got {_kind(v)}")
        if choices is not None and v not in choices:
            self.fail(key, f"must be one of {', '.join(choices)}, got {v!r}")
        return v

    def boolean(self, tab, name, where="", optional=False):
        v, key = self.get(tab, name, where, optional)
        if v is None and optional:
            return None
        if not isinstance(v, bool):
            self.fail(key, f"must be true or false, got {_kind(v)}")
        return v

    def series(self, v, key, length=None, bound=None, low=None, high=None) -> int:
        """Check a list of finite numbers (``high``: each within +-high) and return its length.

        Its length is checked before its items.
        """
        if not isinstance(v, SEQUENCE):
            self.fail(key, f"must be a list of numbers, got {_kind(v)}")
        if length is not None and len(v) != length:
            self.fail(key, f"must have {length} values, got {len(v)}")
        if bound is not None and len(v) > bound:
            self.fail(key, f"must have at most {bound} values (snakeplan's bound on this size), got {len(v)}")
        # the fast test first (parsed JSON has exactly int and float), then item by item
        # (data made in memory may hold numpy floats, which are floats too)
        if not (all(type(x) in (int, float) for x in v) and all(_finite(x) for x in v)):
            i = next((i for i, x in enumerate(v) if not (_is_number(x) and _finite(x))), None)
            if i is not None:
                self.value(v[i], f"{key}[{i}]")
        if high is not None and v and max(map(abs, v)) > high:
            i = next(i for i, x in enumerate(v) if abs(x) > high)
            self.value(v[i], f"{key}[{i}]", high=high)
        if low is not None and len(v) < low:
            self.fail(key, f"must have at least {low} values, got {len(v)}")
        return len(v)

    def matrix(self, v, key, rows, cols, high=None) -> None:
        """Check a list of ``rows`` lists of ``cols`` finite numbers (each within +-high)."""
        if not isinstance(v, SEQUENCE) or len(v) != rows:
            self.fail(key, f"must be a list of {rows} rows, got {_shape(v)}")
        for i, row in enumerate(v):
            self.series(row, f"{key}[{i}]", length=cols, high=high)

    def box(self, v, key, nullable=False, high=None) -> None:
        """Check a limits box: [low, high], or one such pair per base variable."""
        if v is None and nullable:
            return
        pairs = v if isinstance(v, SEQUENCE) and v and all(isinstance(p, SEQUENCE) for p in v) else [v]
        for i, p in enumerate(pairs):
            where = key if pairs is not v else f"{key}[{i}]"
            self.series(p, where, length=2, high=high)
            if not p[0] < p[1]:
                self.fail(where, f"must be [low, high] with low < high, got {p!r}")

    def pose(self, tab, name, where="", high=None) -> None:
        v, key = self.get(tab, name, where)
        self.series(v, key, length=3, high=high)

    def displacement(self, tab, name, where="") -> None:
        d = self.table(tab, name, where)
        for k in POSE:
            self.number(d, k, f"{where}.{name}" if where else name)

def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)

def _finite(v) -> bool:
    try:
        return math.isfinite(v)
    except OverflowError:  # an integer literal too large for a float
        return False

def _kind(v) -> str:
    """Return a value as the error shows it: its JSON type, and the value when short."""
    names = {str: "a string", bool: "a boolean", list: "a list", dict: "a table", type(None): "null"}
    kind = names.get(type(v), type(v).__name__)
    text = repr(v) if not isinstance(v, (*SEQUENCE, dict)) else ""
    return f"{kind} {text}" if text and len(text) <= 40 else kind

def _shape(v) -> str:
    return f"a list of {len(v)}" if isinstance(v, SEQUENCE) else _kind(v)
