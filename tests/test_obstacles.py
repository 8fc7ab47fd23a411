"""Obstacles: the data and command-line forms are read strictly; the exact signed distances
agree with shapely; the NLP's keep-out rows are lower bounds of the true distance from a
point or a segment (so a row held >= margin keeps the robot at least that far), tight on
the discs and within SHARPNESS's stated slack at the polygons' edges; the corridor search
finds a way around a disc on the straight line and every segment it returns is clear."""

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, QhullError

from snakeplan import obstacles as O
from snakeplan.errors import InputError
from snakeplan.structure.plan import obstacle_shape
from snakeplan.verification.plans import signed_gaps

#: exact geometry (numpy vs shapely): round-off
EXACT = 1e-9

coords = st.floats(-3.0, 3.0, allow_nan=False)


@st.composite
def convex_polygons(draw):
    """A convex polygon: the hull of 3-12 random points (its vertices), non-degenerate."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    P = rng.uniform(-1.0, 1.0, (draw(st.integers(3, 12)), 2)) * draw(st.floats(0.1, 2.0)) + rng.uniform(-1, 1, 2)
    try:
        hull = ConvexHull(P)
    except QhullError:  # collinear draw
        return O.Polygon.from_box((0.0, 0.0, 1.0, 0.5))
    if hull.volume < 1e-3:
        return O.Polygon.from_box((0.0, 0.0, 1.0, 0.5))
    return O.Polygon(tuple(map(tuple, P[hull.vertices])))


shapes = st.one_of(
    st.builds(O.Disc, coords, coords, st.floats(0.05, 1.5)),
    st.builds(lambda x, y, w, h: O.Polygon.from_box((x, y, x + w, y + h)), coords, coords,
              st.floats(0.05, 2.0), st.floats(0.05, 2.0)),
    convex_polygons(),
)


def _shapely(ob):
    if isinstance(ob, O.Disc):
        return shapely.Point(ob.x, ob.y), ob.radius
    return shapely.Polygon(ob.vertices), 0.0


@settings(max_examples=60, deadline=None)
@given(shapes, st.integers(0, 2**32 - 1))
def test_signed_distance_is_exact(ob, seed):
    P = np.random.default_rng(seed).uniform(-4, 4, (50, 2))
    g, rad = _shapely(ob)
    pts = shapely.points(P)
    want = shapely.distance(pts, g) - rad
    if rad == 0.0:  # inside a region: minus the distance to its boundary
        inside = shapely.contains(g, pts)
        want = np.where(inside, -shapely.distance(pts, g.boundary), want)
    np.testing.assert_allclose(ob.distance(P), want, atol=EXACT)
    # verify's own exact geometry (shapely, from the data form) agrees
    np.testing.assert_allclose(signed_gaps(pts, obstacle_shape(ob.to_data())), want, atol=EXACT)


@settings(max_examples=60, deadline=None)
@given(shapes, st.integers(0, 2**32 - 1))
def test_keep_out_rows_are_lower_bounds(ob, seed):
    """row(point) <= distance(point), row(segment) <= distance(segment), everywhere (a disc's
    rows are the squared distances: exact)."""
    rng = np.random.default_rng(seed)
    A = rng.uniform(-4, 4, (40, 2))
    B = A + rng.normal(0, 1.0, (40, 2))
    g, rad = _shapely(ob)
    d_pt = shapely.distance(shapely.points(A), g) - rad
    d_seg = shapely.distance(shapely.linestrings(np.stack([A, B], axis=1)), g) - rad
    for a, b, dp, ds in zip(A, B, d_pt, d_seg):
        row_p, lb0 = O.keep_out_row(ob, 0.0, point=a, lib=np)
        row_s, _ = O.keep_out_row(ob, 0.0, segment=(a, b), lib=np)
        if isinstance(ob, O.Disc):  # squared distances to the centre: row >= (R + margin)^2
            assert lb0 == pytest.approx(ob.radius**2)
            assert math.sqrt(row_p) - ob.radius == pytest.approx(dp, abs=EXACT)
            assert math.sqrt(row_s) - ob.radius == pytest.approx(ds, abs=EXACT)
        else:
            assert row_p <= max(dp, 0.0) + EXACT or (dp <= 0 and row_p <= EXACT)
            assert row_s <= ds + EXACT


def test_polygon_rows_are_tight_on_the_edges():
    """Outside a box, beside an edge, the point row is the distance minus at most log(4) /
    SHARPNESS (the smooth max of the 4 edge terms), a segment's minus at most (log(6) +
    log(2)) / SHARPNESS (the smooth max of 6 axes over the smooth min of 2 endpoints)."""
    box = O.Polygon.from_box((0.0, 0.0, 1.0, 1.0))
    slack = math.log(4) / O.SHARPNESS
    for p, d in (((0.5, 1.3), 0.3), ((1.2, 0.5), 0.2), ((-0.1, 0.4), 0.1)):
        row, _ = O.keep_out_row(box, 0.0, point=np.array(p), lib=np)
        assert d - slack - 1e-12 <= row <= d
    # a segment parallel to the top edge, 0.25 m above it, overhanging both corners
    row, _ = O.keep_out_row(box, 0.0, segment=(np.array([-0.5, 1.25]), np.array([1.5, 1.25])), lib=np)
    assert 0.25 - (math.log(6) + math.log(2)) / O.SHARPNESS - 1e-12 <= row <= 0.25
    # a segment through the box: the row is negative (a keep-out row held >= 0 refuses it)
    row, _ = O.keep_out_row(box, 0.0, segment=(np.array([-0.5, 0.5]), np.array([1.5, 0.6])), lib=np)
    assert row < 0


def test_data_and_text_forms():
    assert O.from_data([1, 2, 0.5]) == O.Disc(1.0, 2.0, 0.5)
    assert O.from_data({"disc": [1, 2, 0.5]}) == O.Disc(1.0, 2.0, 0.5)
    box = O.from_data({"box": [0, 0, 2, 1]})
    assert box.to_data() == {"box": [0.0, 0.0, 2.0, 1.0]}
    assert box.vertices == ((0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0))
    # a clockwise polygon is stored counter-clockwise; its data form round-trips
    tri = O.from_data({"polygon": [[0, 0], [0, 1], [1, 0]]})
    assert tri.vertices == ((1.0, 0.0), (0.0, 1.0), (0.0, 0.0))
    assert O.from_data(tri.to_data()) == tri
    assert O.from_text("1,2,0.5") == O.Disc(1.0, 2.0, 0.5)
    assert O.from_text("box:0,0,2,1") == box
    assert O.from_text("polygon:0,0,1,0,0,1").vertices == ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0))


@pytest.mark.parametrize("value, message", [
    ({"polygon": [[0, 0], [2, 0], [1, 0.2], [2, 1], [0, 1]]}, "must be convex"),
    ({"polygon": [[0, 0], [1, 1], [2, 2]]}, "positive area"),
    ({"polygon": [[0, 0], [1, 0]]}, "3 to 64 vertices"),
    ({"polygon": [[0, 0], [1, 0], [1, 0], [0, 1]]}, "two equal consecutive vertices"),
    ({"box": [1, 0, 0, 1]}, "x_min < x_max"),
    ({"box": [0, 0, 1]}, r"needs \[x_min, y_min, x_max, y_max\]"),
    ([0, 0, -1], "positive radius"),
    ([0, 0, math.nan], "finite"),
    ([2e4, 0, 1], "within 10000 m"),
    ({"ring": [0, 0, 1]}, "an obstacle is"),
])
def test_bad_obstacles_are_refused_with_the_reason(value, message):
    with pytest.raises(InputError, match=f"goal.obstacles\\[0\\]: .*{message}"):
        O.from_data(value, "goal.obstacles[0]")


@pytest.mark.parametrize("text, message", [
    ("box:0,0,1", "needs"), ("polygon:0,0,1,0,1", "x, y pairs"), ("ring:0,0,1", "unknown shape"),
    ("1,2,x", "numbers separated by commas"),
])
def test_bad_command_line_obstacles(text, message):
    with pytest.raises(InputError, match=message):
        O.from_text(text)


def test_corridor_goes_around_a_disc_on_the_line():
    pytest.importorskip("ompl")
    from snakeplan.planning.corridor import (
        blocked,
        corridor,
        segment_clearance,
        waypoint_poses,
    )

    disc = O.Disc(0.5, 0.25, 0.1)
    assert blocked((0, 0, 0), (1, 0.5, 0), [disc], 0.15) == [1]
    W = corridor((0, 0, 0), (1, 0.5, 0), [disc], 0.2, seed=0)
    assert W is not None and len(W) >= 3
    np.testing.assert_allclose(W[[0, -1]], [[0, 0], [1, 0.5]])
    assert min(segment_clearance(disc, W[i], W[i + 1]) for i in range(len(W) - 1)) >= 0.2
    # the same problem gives the same corridor (OMPL's generator is seeded)
    np.testing.assert_array_equal(corridor((0, 0, 0), (1, 0.5, 0), [disc], 0.2, seed=0), W)
    poses = waypoint_poses(W, 0.0, 3 * math.pi / 2)  # the shorter turn: -pi/2
    assert poses[-1, 2] == pytest.approx(-math.pi / 2)
    assert np.all(np.diff(poses[:, 2]) <= 0)
    # a wall with no gap wide enough: no corridor through it, one around it
    wall = [O.Polygon.from_box((0.4, -3.0, 0.6, 3.0))]
    W = corridor((0, 0, 0), (1, 0, 0), wall, 0.1, seed=0)
    assert W is not None and np.max(np.abs(W[:, 1])) > 3.0


def test_a_goal_or_start_inside_a_box_or_polygon_is_refused_naming_it():
    from snakeplan.planning import PlanProblem

    box = O.Polygon.from_box((0.9, 0.4, 1.1, 0.6))
    with pytest.raises(InputError, match=r"the plan's goal \(1, 0.5\) lies inside obstacle 2 \(box \[0.9, 1.1\] x "
                                         r"\[0.4, 0.6\], grown by the clearance 0.05\)"):
        PlanProblem(goal=(1.0, 0.5, 0.0), obstacles=([5.0, 5.0, 0.1], box))
    tri = {"polygon": [[-0.1, -0.1], [0.1, -0.1], [0.0, 0.1]]}
    with pytest.raises(InputError, match=r"the plan's start \(0, 0\) lies inside obstacle 1 \(polygon of 3 vertices"):
        PlanProblem(goal=(1.0, 0.5, 0.0), obstacles=(tri,))
    # just outside the clearance: accepted
    PlanProblem(goal=(1.0, 0.5, 0.0), obstacles=(O.Polygon.from_box((1.06, 0.4, 1.2, 0.6)),))


def test_plan_files_carry_the_obstacles_data_forms(tmp_path):
    """A problem file's boxes and polygons load through the strict schema and come back in
    the plan file's data form; a concave polygon names its key."""
    from snakeplan.planning import load_plan_problem, plan_problem_to_dict

    path = tmp_path / "p.toml"
    head = ('schema = "snakeplan.problem/1"\n[system]\nname = "variable_inertia_snakeboard"\n'
            '[goal]\npose = [2.0, 0.0, 0.0]\n')
    path.write_text(head + 'obstacles = [[1.0, 1.0, 0.2], {box = [0.5, -1.0, 0.7, -0.4]}, '
                           '{polygon = [[1.2, 0.3], [1.4, 0.3], [1.3, 0.6]]}]\n')
    pp = load_plan_problem(path)
    assert [type(o).__name__ for o in pp.obstacles] == ["Disc", "Polygon", "Polygon"]
    assert plan_problem_to_dict(pp)["goal"]["obstacles"] == [
        [1.0, 1.0, 0.2], {"box": [0.5, -1.0, 0.7, -0.4]}, {"polygon": [[1.2, 0.3], [1.4, 0.3], [1.3, 0.6]]}]
    path.write_text(head + 'obstacles = [{polygon = [[0, 0], [2, 0], [1, 0.2], [2, 1], [0, 1]]}]\n')
    with pytest.raises(InputError, match=r"p.toml: key goal.obstacles\[0\]: a polygon must be convex"):
        load_plan_problem(path)


class _Robot:
    """A stand-in robot: two wheel contacts and two links fixed in the body frame, whatever r."""

    wheels = ((0.3, 0.1), (-0.2, -0.15))
    links = (((0.0, 0.0), (0.4, 0.0)), ((-0.25, 0.2), (0.1, -0.3)))

    def drawing(self, r):
        n = len(np.atleast_2d(r))
        return {"wheel_contacts": np.broadcast_to(np.array(self.wheels), (n, 2, 2)),
                "links": np.broadcast_to(np.array(self.links), (n, 2, 2, 2))}


@settings(max_examples=40, deadline=None)
@given(st.lists(shapes, min_size=1, max_size=3), st.integers(0, 2**32 - 1))
def test_footprint_clearance_is_exact_for_points_and_a_close_lower_bound_for_links(obs, seed):
    """Against shapely on every placed point and link: the origin and the wheels exactly, the
    links from below and within half the link spacing."""
    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(-3, 3, (20, 2)), rng.uniform(-math.pi, math.pi, 20)])
    robot = _Robot()

    def placed(P):  # body-frame point -> world points (20, 2)
        c, s_ = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        return np.column_stack([poses[:, 0] + c * P[0] - s_ * P[1], poses[:, 1] + s_ * P[0] + c * P[1]])

    def exact(geoms):
        return min(float(np.min(signed_gaps(geoms, obstacle_shape(ob.to_data())))) for ob in obs)

    points = [poses[:, :2]] + [placed(w) for w in robot.wheels]
    want_points = min(exact(shapely.points(P)) for P in points)
    want_origin = exact(shapely.points(poses[:, :2]))
    segs = [shapely.linestrings(np.stack([placed(a), placed(b)], axis=1)) for a, b in robot.links]
    want_body = min([want_points] + [exact(g) for g in segs])
    r = np.zeros((20, 2))
    assert O.footprint_clearance(obs, poses, r, robot, "origin") == pytest.approx(want_origin, abs=EXACT)
    assert O.footprint_clearance(obs, poses, r, robot, "wheels") == pytest.approx(want_points, abs=EXACT)
    got = O.footprint_clearance(obs, poses, r, robot, "body")
    if want_body > 0:
        assert want_body - O.LINK_SPACING / 2 - EXACT <= got <= want_body + EXACT
    else:  # a link meets an obstacle (verify's depth of a crossing link is its own estimate)
        assert got <= EXACT
    assert O.footprint_clearance((), poses) == math.inf
