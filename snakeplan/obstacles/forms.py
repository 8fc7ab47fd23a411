"""The obstacles' data and command-line forms.

The data form, in problem and plan files (``goal.obstacles``): a disc ``[x, y, radius]`` (or
``{disc = [x, y, radius]}``), a box ``{box = [x_min, y_min, x_max, y_max]}``, a convex polygon
``{polygon = [[x1, y1], [x2, y2], ...]}`` (three or more vertices, either orientation). On the
command line: ``--obstacle X,Y,R``, ``--obstacle box:XMIN,YMIN,XMAX,YMAX``, ``--obstacle
polygon:X1,Y1,X2,Y2,...``.

:func:`from_data` and :func:`from_text` read them into a :class:`~snakeplan.obstacles.shapes.Disc`
or :class:`~snakeplan.obstacles.shapes.Polygon`, an InputError saying why a value does not make
a valid shape; each shape's ``to_data`` writes its data form back.
"""

from __future__ import annotations

from ..errors import InputError
from .shapes import Disc, Polygon


def from_data(value, where: str | None = None):
    """Return an obstacle from its data form (see the module docstring).

    An InputError says why (after ``where: ``, when given).

    Parameters
    ----------
    value : list, tuple, dict, Disc or Polygon
        ``[x, y, radius]``, ``{"disc": [x, y, radius]}``, ``{"box": [x_min, y_min, x_max,
        y_max]}``, ``{"polygon": [[x, y], ...]}`` (m), or an obstacle, returned as it is.
    where : str, optional
        Where the value was read (a file and key, a flag), put before the reason.

    Returns
    -------
    Disc or Polygon
        The obstacle.

    Raises
    ------
    InputError
        The value is none of these forms, or its numbers do not make a valid shape.
    """
    try:
        if isinstance(value, (list, tuple)):
            if len(value) != 3:
                raise InputError(f"a disc is [x, y, radius], got {len(value)} values")
            return Disc(*value)
        if isinstance(value, dict) and len(value) == 1:
            (kind, v), = value.items()
            if kind == "disc" and isinstance(v, (list, tuple)) and len(v) == 3:
                return Disc(*v)
            if kind == "box" and isinstance(v, (list, tuple)):
                return Polygon.from_box(v)
            if kind == "polygon" and isinstance(v, (list, tuple)):
                return Polygon(tuple(v))
        if isinstance(value, (Disc, Polygon)):
            return value
    except InputError as exc:
        raise InputError(f"{where}: {exc}" if where else str(exc)) from None
    raise InputError(f"{where + ': ' if where else ''}an obstacle is [x, y, radius], {{disc = [x, y, radius]}}, "
                     "{box = [x_min, y_min, x_max, y_max]} or {polygon = [[x, y], ...]}")


def from_text(text: str):
    """Return an obstacle from its command-line form (``--obstacle``).

    The forms are ``X,Y,R``, ``disc:X,Y,R``, ``box:XMIN,YMIN,XMAX,YMAX`` or
    ``polygon:X1,Y1,X2,Y2,...`` (m).

    Parameters
    ----------
    text : str
        The flag's value.

    Returns
    -------
    Disc or Polygon
        The obstacle.

    Raises
    ------
    InputError
        Not numbers separated by commas, an unknown shape, an odd number of polygon
        coordinates, or numbers that do not make a valid shape; the message names the flag.
    """
    kind, _, rest = text.partition(":") if ":" in text else ("disc", "", text)
    parts = [p.strip() for p in rest.split(",")]
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"--obstacle {text!r}: expected numbers separated by commas") from None
    if kind.strip() == "polygon":
        if len(nums) % 2:
            raise InputError(f"--obstacle {text!r}: a polygon needs x, y pairs")
        return from_data({"polygon": [nums[i:i + 2] for i in range(0, len(nums), 2)]}, f"--obstacle {text!r}")
    if kind.strip() not in ("disc", "box"):
        raise InputError(f"--obstacle {text!r}: unknown shape {kind!r}; valid: disc, box, polygon")
    return from_data({kind.strip(): nums}, f"--obstacle {text!r}")
