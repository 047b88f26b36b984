"""The replay trail's vertices (omniq.logs.story.chord_vertices): a path drawn with fewer capsules stays
within the tolerance of every logged point, keeps corners and turning points, and the vertices up to a
moment do not change as the path grows (the trail of a video does not flicker). A trail too long even so
is thinned by a power-of-two stride (`thinned`), which keeps that property between the stride's
doublings."""

from __future__ import annotations

import numpy as np

from omniq.logs.story import chord_vertices, thinned

TOL = 0.002


def _distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    a, b = polyline[:-1], polyline[1:]
    d = b - a
    rel = points[:, None, :] - a[None]
    along = np.clip(np.einsum("pkc,kc->pk", rel, d) / np.maximum(np.einsum("kc,kc->k", d, d), 1e-30), 0, 1)
    return np.min(np.linalg.norm(rel - along[..., None] * d[None], axis=2), axis=1)


def _wander(n: int, seed: int) -> np.ndarray:
    """A path in 2 cm steps whose heading drifts and sometimes turns sharply, as a learner's does."""
    rng = np.random.default_rng(seed)
    heading = np.cumsum(rng.normal(0.0, 0.05, n) + np.where(rng.random(n) < 0.02, rng.normal(0, 1.5, n), 0))
    return np.cumsum(0.02 * np.stack([np.cos(heading), np.sin(heading)], axis=1), axis=0)


def test_a_straight_leg_is_one_segment_and_a_corner_is_kept() -> None:
    x = np.linspace(0.0, 2.0, 101)
    straight = np.stack([x, 0.0005 * np.sin(37 * x)], axis=1)  # wobbles well inside the tolerance
    assert chord_vertices(straight, TOL).tolist() == [0, 100]
    corner = np.vstack([np.stack([x, 0 * x], axis=1), np.stack([2 + 0 * x[1:], x[1:]], axis=1)])
    assert chord_vertices(corner, TOL).tolist() == [0, 100, 200]


def test_a_path_that_turns_back_keeps_its_turning_point() -> None:
    out = np.linspace(0.0, 1.0, 51)
    back = np.concatenate([out, out[-2::-1][:30]])
    path = np.stack([back, np.zeros_like(back)], axis=1)  # all on one line: only the segment test sees it
    assert 50 in chord_vertices(path, TOL).tolist()


def test_every_logged_point_stays_within_the_tolerance_of_the_drawn_trail() -> None:
    for seed in range(3):
        path = _wander(1500, seed)
        kept = chord_vertices(path, TOL)
        assert kept[0] == 0 and kept[-1] == len(path) - 1 and np.all(np.diff(kept) > 0)
        assert len(kept) < len(path) / 3  # what the trail saves: capsules to draw each frame
        assert _distance_to_polyline(path, path[kept]).max() <= TOL + 1e-12


def test_the_vertices_up_to_a_moment_do_not_change_as_the_path_grows() -> None:
    path = _wander(800, 7)
    whole = chord_vertices(path, TOL)
    for m in (3, 50, 333, 799):
        head = chord_vertices(path[:m], TOL)
        assert head.tolist() == [v for v in whole.tolist() if v < m - 1] + [m - 1]


def test_a_long_straight_run_keeps_a_vertex_every_so_often_and_stays_linear() -> None:
    import time

    x = np.linspace(0.0, 400.0, 20_001)  # 400 m in 2 cm steps, dead straight
    line = np.stack([x, 0 * x], axis=1)
    start = time.process_time()
    kept = chord_vertices(line, TOL, longest=256)
    assert time.process_time() - start < 5.0  # quadratic would be minutes
    assert np.diff(kept).max() <= 256 and len(kept) < 100
    assert chord_vertices(line[:1000], TOL, longest=256).tolist()[:-1] == [v for v in kept if v < 999]


def test_a_thinned_trail_keeps_its_ends_fits_and_changes_only_where_its_stride_doubles() -> None:
    most = 50
    assert thinned(np.arange(most), most).tolist() == list(range(most))  # short enough: all of it
    before, changes = None, 0
    for n in range(most + 1, 5000):
        idx = np.arange(0, 3 * n, 3)  # vertex indices, as the trail's are: increasing, not contiguous
        kept = thinned(idx, most)
        assert len(kept) <= most and kept[0] == idx[0] and kept[-1] == idx[-1]
        assert np.all(np.diff(kept) > 0) and np.isin(kept, idx).all()
        if before is not None and kept[: len(before) - 1].tolist() != before[:-1].tolist():
            changes += 1  # the vertices drawn before, the last aside, moved
        before = kept
    assert changes == 6  # once per doubling of the stride, 2 to 128 (linspace moved them 4,848 times)
