"""The grid of a sweep: axes over problem-file keys, and the continuation order over it.

A sweep varies dotted keys of a problem file (``system.params.L``, ``limits.alpha_dot``,
``gait.period``, ``objective.maximize``...) over a Cartesian grid. Each point warm-starts
from a *parent*: a grid neighbour one step closer to the grid's centre. The parents form a
tree rooted at the centre point (solved cold), whose branches run along the first axis from a
spine along the others, so

- every point but the root warm-starts from a solved neighbour (continuation),
- independent branches run in parallel (two along every line through the centre), and
- the tree depends only on the grid, never on the number of workers: a sweep gives the
  same results serially and on any cluster.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product

import numpy as np

from ..bounds import MAX_SWEEP_POINTS
from ..errors import InputError

#: Values of a START:STOP:COUNT range are rounded to this many significant digits, so that
#: 0.3:0.9:7 gives 0.4, not 0.39999999999999997, in files and tables.
RANGE_DIGITS = 12


@dataclass(frozen=True)
class Axis:
    """One varied key.

    Frozen; the constructor checks the values.

    Attributes
    ----------
    key : str
        Dotted key of the problem file, e.g. ``system.params.L``.
    values : tuple
        The values, in sweep order (numbers, strings or booleans as in TOML; a number for a
        ``[low, high]`` key such as ``limits.alpha_dot`` means the symmetric box ``[-v, v]``).

    Raises
    ------
    InputError
        If there are no values, or a value is repeated.
    """

    key: str
    values: tuple

    def __post_init__(self):
        """Check that there are values and that none is repeated.

        Raises
        ------
        InputError
            If there are no values, or a value is repeated (compared by repr).
        """
        if not self.values:
            raise InputError(f"--vary {self.key}: no values")
        if len(set(map(repr, self.values))) != len(self.values):
            raise InputError(f"--vary {self.key}: repeated values {list(self.values)}")

    @property
    def text(self) -> str:
        """The axis as a --vary argument (listed values).

        Returns
        -------
        str
            ``KEY=v1,v2,...``, floats by their repr and booleans as ``true``/``false``.
        """
        return f"{self.key}=" + ",".join(_format(v) for v in self.values)


def _format(v) -> str:
    return repr(v) if isinstance(v, float) else str(v).lower() if isinstance(v, bool) else str(v)


def _round(v: float) -> float:
    if v == 0.0 or not math.isfinite(v):
        return float(v)
    return float(f"{v:.{RANGE_DIGITS}g}")


def parse_vary(text: str) -> Axis:
    """Return an axis from a --vary argument.

    ``KEY=START:STOP:COUNT`` gives COUNT evenly spaced values, ends included, rounded to
    RANGE_DIGITS significant digits (integers when the ends and all values are whole);
    ``KEY=v1,v2,...`` gives listed values, each read as TOML: numbers, true/false, or a bare
    string.

    Parameters
    ----------
    text : str
        ``KEY=START:STOP:COUNT`` or ``KEY=v1,v2,...``.

    Returns
    -------
    Axis
        The key and its values.

    Raises
    ------
    InputError
        If the text is not of either form, a range's ends are not finite, its COUNT is not an
        integer from 1 to MAX_SWEEP_POINTS, or the values are empty or repeated.

    Examples
    --------
    >>> parse_vary("system.params.L=0.3:0.9:4").values
    (0.3, 0.5, 0.7, 0.9)
    >>> parse_vary("transcription.intervals=20:40:3").values
    (20, 30, 40)
    >>> parse_vary("objective.maximize=x,theta").values
    ('x', 'theta')
    """
    from ..problems import parse_value

    key, sep, spec = str(text).partition("=")
    key, spec = key.strip(), spec.strip()
    if not sep or not key or not spec:
        raise InputError(f"--vary expects KEY=START:STOP:COUNT or KEY=v1,v2,..., got {text!r}")
    if ":" in spec:
        parts = spec.split(":")
        try:
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise InputError(f"--vary {key}: a range is START:STOP:COUNT with an integer COUNT, got {spec!r}") from None
        if count < 1 or not (math.isfinite(start) and math.isfinite(stop)):
            raise InputError(f"--vary {key}: a range needs finite ends and COUNT >= 1, got {spec!r}")
        if count > MAX_SWEEP_POINTS:  # before np.linspace allocates it
            raise InputError(f"--vary {key}: COUNT must be <= {MAX_SWEEP_POINTS} (the most points of a sweep), "
                             f"got {count}")
        values = tuple(_round(v) for v in (np.linspace(start, stop, count) if count > 1 else [start]))
        if all(v == int(v) for v in values) and start == int(start) and stop == int(stop):
            values = tuple(int(v) for v in values)  # 20:40:3 -> 20, 30, 40 for integer keys (intervals)
    else:
        values = tuple(parse_value(p.strip()) for p in spec.split(",") if p.strip())
    return Axis(key, values)


class SweepGrid:
    """The Cartesian product of axes, with point names and the continuation tree.

    Points are index tuples ``(i_0, ..., i_{d-1})``; ``point_id`` numbers them in C order
    (last axis fastest) as ``p0000``, ``p0001``, ... (at least four digits).

    Parameters
    ----------
    axes : iterable of Axis
        The varied keys, each once; the first axis gives the continuation lines.

    Attributes
    ----------
    axes : tuple of Axis
        The axes, in the order given.
    shape : tuple of int
        The number of values of each axis.
    size : int
        The number of points, at most MAX_SWEEP_POINTS.
    centre : tuple of int
        The root of the continuation tree: the middle of every axis (the lower middle for an
        even count).

    Raises
    ------
    InputError
        If there are no axes, a key is given twice, or the grid has more than
        MAX_SWEEP_POINTS points.
    """

    def __init__(self, axes):
        self.axes = tuple(axes)
        if not self.axes:
            raise InputError("a sweep needs at least one --vary KEY=...")
        keys = [a.key for a in self.axes]
        if len(set(keys)) != len(keys):
            raise InputError(f"--vary: a key is given twice ({', '.join(keys)})")
        self.shape = tuple(len(a.values) for a in self.axes)
        self.size = math.prod(self.shape)
        if self.size > MAX_SWEEP_POINTS:
            raise InputError(f"--vary: the grid has {self.size} points; a sweep has at most {MAX_SWEEP_POINTS}")
        self._width = max(4, len(str(self.size - 1)))
        # the root: the middle of every axis (the lower middle for an even count)
        self.centre = tuple((n - 1) // 2 for n in self.shape)

    @property
    def keys(self) -> list[str]:
        """The varied keys.

        Returns
        -------
        list of str
            The axes' dotted keys, in axis order.
        """
        return [a.key for a in self.axes]

    def indices(self) -> list[tuple[int, ...]]:
        """Return all points in C order.

        Returns
        -------
        list of tuple of int
            The index tuples, last axis fastest.
        """
        return list(product(*(range(n) for n in self.shape)))

    def point_id(self, index) -> str:
        """Return the name of a point.

        Parameters
        ----------
        index : tuple of int
            The point's index tuple.

        Returns
        -------
        str
            ``p`` and the point's number in C order, zero-padded to at least four digits.
        """
        flat = int(np.ravel_multi_index(tuple(index), self.shape))
        return f"p{flat:0{self._width}d}"

    def values(self, index) -> dict:
        """Return {key: value} of a point.

        Parameters
        ----------
        index : tuple of int
            The point's index tuple.

        Returns
        -------
        dict
            The point's value of each varied key.
        """
        return {a.key: a.values[i] for a, i in zip(self.axes, index)}

    def parent(self, index) -> tuple[int, ...] | None:
        """Return the neighbour a point warm-starts from.

        One step toward the centre along the first axis on which it is off-centre.

        Parameters
        ----------
        index : tuple of int
            The point's index tuple.

        Returns
        -------
        tuple of int or None
            The parent's index tuple; None for the root (:attr:`centre`).
        """
        for k, (i, c) in enumerate(zip(index, self.centre)):
            if i != c:
                step = list(index)
                step[k] += 1 if i < c else -1
                return tuple(step)
        return None

    def depth(self, index) -> int:
        """Return the number of continuation steps from the root.

        Parameters
        ----------
        index : tuple of int
            The point's index tuple.

        Returns
        -------
        int
            The grid distance from the centre (the sum of the index steps along every axis).
        """
        return sum(abs(i - c) for i, c in zip(index, self.centre))

    def order(self) -> list[tuple[int, ...]]:
        """Return a serial order in which every point comes after its parent (by depth, then C order).

        Returns
        -------
        list of tuple of int
            All index tuples, the root first.
        """
        return sorted(self.indices(), key=lambda ix: (self.depth(ix), ix))

    def neighbours(self, index) -> list[tuple[int, ...]]:
        """Return the grid neighbours (one step along one axis), the parent first, then in C order.

        Parameters
        ----------
        index : tuple of int
            The point's index tuple.

        Returns
        -------
        list of tuple of int
            The neighbours' index tuples.
        """
        out = []
        for k, n in enumerate(self.shape):
            for step in (-1, 1):
                j = index[k] + step
                if 0 <= j < n:
                    nb = list(index)
                    nb[k] = j
                    out.append(tuple(nb))
        p = self.parent(index)
        return ([p] if p is not None else []) + sorted(nb for nb in out if nb != p)

    def critical_path(self) -> int:
        """Return the solves on the longest parent chain: the least serial work with unlimited workers.

        Returns
        -------
        int
            1 + the largest depth of a point.
        """
        return 1 + max(self.depth(ix) for ix in self.indices())
