"""Analytic leg geometry against hand-computed values and its own invariants.

Vector arrays are component-major (3, ...), as in `mkmquad_cli.encode.leg_geometry`.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mkmquad_cli.encode.leg_geometry import half_plane, two_sphere, wrist_from_scalars


def test_two_sphere_hand_computed():
    # A 3-4-5 triangle: top at the origin, bottom 5 below; the middle joint is 3 from the top
    # and 4 from the bottom: z = (9 - 16 + 25) / 10 = 1.8 along the axis, y = sqrt(9 - 3.24) = 2.4.
    p, clamped = two_sphere(np.zeros((3, 1)), np.array([[0.0, -5.0, 0.0]]).T, 3.0, 4.0,
                            np.array([[1.0, 0.0, 0.0]]).T)
    np.testing.assert_allclose(p.T, [[2.4, -1.8, 0.0]], atol=1e-12)
    assert not clamped.any()


def test_two_sphere_uses_the_half_plane_side_and_reorthogonalizes_it():
    # A plane vector not perpendicular to the axis still picks the side it leans to.
    p, _ = two_sphere(np.zeros((3, 1)), np.array([[0.0, -5.0, 0.0]]).T, 3.0, 4.0,
                      np.array([[-1.0, -3.0, 0.0]]).T)
    np.testing.assert_allclose(p.T, [[-2.4, -1.8, 0.0]], atol=1e-12)


def test_out_of_reach_is_clamped_on_the_axis_never_nan():
    top, bottom = np.zeros((3, 2)), np.array([[0.0, -10.0, 0.0], [0.0, -0.5, 0.0]]).T
    p, clamped = two_sphere(top, bottom, 3.0, 4.0, np.array([[1.0, 0, 0], [1.0, 0, 0]]).T)
    assert clamped.tolist() == [True, True]
    np.testing.assert_allclose(p[:, 0], [0.0, -10.0 * 3 / 7, 0.0])  # ratio r1 : r2 on the axis
    assert np.isfinite(p).all()


def test_half_plane_falls_back_on_a_straight_leg():
    axis = np.array([[0.0, -1.0, 0.0]]).T
    u = half_plane(axis, np.array([[0.0, -2.0, 0.0]]).T, np.array([[1.0, 0.5, 0.0]]).T)
    np.testing.assert_allclose(u.T, [[1.0, 0.0, 0.0]])


vec = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3)


@settings(max_examples=200, deadline=None)
@given(vec, vec, vec, st.floats(0.2, 0.5), st.floats(0.2, 0.5), st.floats(0.05, 0.3),
       st.floats(0.05, 0.2))
def test_mission_formula_rebuilds_any_reachable_leg(a, b, c, h, u, m, p):
    """Scalars and half-plane measured on a random leg give the same wrist and extremity back."""
    sh = np.zeros(3)
    d1, d2 = np.array(a) + [0, -2, 0], np.array(b) + [0.3, -2, 0]
    wrist = sh + (h + u) * 0.9 * d1 / np.linalg.norm(d1)
    ext = wrist + (m + p) * 0.95 * d2 / np.linalg.norm(d2)
    axis = (ext - sh) / np.linalg.norm(ext - sh)
    plane = half_plane(axis[:, None], (wrist - sh)[:, None], (np.array(c) + [1e-3, 0, 0])[:, None])
    s = np.array([[np.linalg.norm(wrist - sh) / (h + u), np.linalg.norm(ext - wrist) / (m + p),
                   np.linalg.norm(ext - sh) / (h + u + m + p)]]).T
    w2, e2, clamped = wrist_from_scalars(sh[:, None], axis[:, None], plane, h + u, m + p, s)
    assert not clamped.any()
    np.testing.assert_allclose(e2[:, 0], ext, atol=1e-9)
    np.testing.assert_allclose(w2[:, 0], wrist, atol=1e-7)


def test_a_reused_workspace_gives_the_same_bits_and_allocates_no_more():
    """The engine's kernels write into a workspace; a second call with the same workspace
    allocates nothing new and gives exactly what a fresh call gives."""
    from mkmquad_cli.core.workspace import Workspace

    rng = np.random.default_rng(5)
    top, bottom, plane = (rng.normal(size=(3, 4, 300)) for _ in range(3))
    plane[:, 0, :7] = 0.0  # some undefined planes: the fallback branch
    r1, r2 = rng.uniform(0.5, 1.5, (2, 4, 300))
    want, want_clamped = two_sphere(top, bottom, r1, r2, plane)
    ws = Workspace()
    first = two_sphere(top, bottom, r1, r2, plane, ws)[0].copy()
    held = ws.nbytes
    got, clamped = two_sphere(top, bottom, r1, r2, plane, ws)
    assert ws.nbytes == held
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(first, want)
    np.testing.assert_array_equal(clamped, want_clamped)
    assert want_clamped.any() and not want_clamped.all()


def test_single_vectors_work_as_arrays_of_one():
    plane = np.array([0.0, 1.0, 0.0])
    point, clamped = two_sphere(np.zeros(3), np.array([2.0, 0.0, 0.0]), 1.5, 1.5, plane)
    np.testing.assert_allclose(point, [1.0, np.sqrt(1.5**2 - 1.0), 0.0])
    assert not clamped
    np.testing.assert_array_equal(half_plane(np.array([1.0, 0, 0]), np.array([1.0, 0, 0]),
                                             np.array([0, 0, 1.0])), [0, 0, 1.0])  # fallback
