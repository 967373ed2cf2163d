"""Properties of tether.model.kinematics (paper §7).

The main oracle is an independent time-stepping integration of the profile
written here from the profile's definition (velocity-selected stages, stop
accelerating at v_n or half distance, cruise, decelerate through the same
stages in reverse). The closed form must agree with it within tolerances that
follow from the step size; a deliberately wrong closed form must not.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tether.model import kinematics as kin
from tether.model.errors import ProfileError, TetherError
from tether.model.kinematics import KinematicsError, Motion, Profile

# --------------------------------------------------------------------------
# strategies


@st.composite
def profile_pairs(draw, max_stages: int = 4) -> list[tuple[float, float]]:
    n = draw(st.integers(1, max_stages))
    pairs, v = [], 0.0
    for _ in range(n):
        v += draw(st.floats(5.0, 800.0))
        pairs.append((draw(st.floats(100.0, 10000.0)), v))
    return pairs


profiles = profile_pairs().map(Profile.from_pairs)
lengths = st.floats(0.01, 3000.0)
coords = st.floats(0.0, 1200.0)


@st.composite
def paths(draw, max_points: int = 6) -> list[tuple[float, float]]:
    """Via points; sometimes a point repeats, giving a zero-length segment."""
    points = [(draw(coords), draw(coords))]
    for _ in range(draw(st.integers(0, max_points - 1))):
        repeat = draw(st.integers(0, 5)) == 0
        points.append(points[-1] if repeat else (draw(coords), draw(coords)))
    return points


# --------------------------------------------------------------------------
# the independent integrator


def _stage_up(pairs, v):
    """Accelerating at speed v: the first stage whose target speed is above v."""
    return next(i for i, (_, vi) in enumerate(pairs) if v < vi)


def _stage_down(pairs, v):
    """Decelerating at speed v: the stage whose speed band (v_{i-1}, v_i] holds v."""
    return next(i for i, (_, vi) in enumerate(pairs) if v <= vi)


def _accelerate(pairs, v, h):
    """Advance speed v for h seconds; returns (distance, new speed)."""
    vmax, s = pairs[-1][1], 0.0
    while h > 0.0 and v < vmax:
        a, target = pairs[_stage_up(pairs, v)]
        to_target = (target - v) / a
        tau = min(h, to_target)
        v_new = target if tau == to_target else min(v + a * tau, target)  # land on the band edge
        s += 0.5 * (v + v_new) * tau
        v, h = v_new, h - tau
    return s + v * h, v


def _decelerate(pairs, v, h):
    """Brake from speed v for up to h seconds; returns (distance, new speed, time used)."""
    s, used = 0.0, 0.0
    while h - used > 0.0 and v > 0.0:
        i = _stage_down(pairs, v)
        floor = pairs[i - 1][1] if i > 0 else 0.0
        a = pairs[i][0]
        to_floor = (v - floor) / a
        tau = min(h - used, to_floor)
        v_new = floor if tau == to_floor else max(v - a * tau, floor)
        s += 0.5 * (v + v_new) * tau
        v, used = v_new, used + tau
    return s, v, used


def integrate(pairs, d, dt):
    """Step a segment of length d; returns (total time, [(t, s), ...])."""
    t = s = v = 0.0
    samples = [(0.0, 0.0)]
    while v < pairs[-1][1] and s < d / 2:
        ds, v = _accelerate(pairs, v, dt)
        s, t = s + ds, t + dt
        samples.append((t, s))
    ramp = s
    while s < d - ramp:
        s, t = s + v * dt, t + dt
        samples.append((t, s))
    while v > 0.0:
        ds, v, used = _decelerate(pairs, v, dt)
        s, t = s + ds, t + used
        samples.append((t, s))
    return t, samples


def step_for(pairs, d, steps=1500):
    """A time step giving about `steps` steps: a coarse run finds the scale."""
    vmax, amax = pairs[-1][1], max(a for a, _ in pairs)
    lower = max(d / vmax, 2.0 * math.sqrt(d / amax))  # no motion can be faster
    coarse, _ = integrate(pairs, d, lower / 100)
    return coarse / steps


def mismatches(pairs, d, total_time, distance_at):
    """How a closed form (total_time, distance_at(t)) disagrees with integration.

    The integrated motion stops accelerating and cruising at step boundaries,
    so it runs up to one step long in each of accelerate, cruise and the
    mirrored deceleration (3 dt), and covers at most 2 v_max dt too much.
    """
    dt = step_for(pairs, d)
    t_num, samples = integrate(pairs, d, dt)
    tol_t = 3.0 * dt + 1e-9 * t_num
    tol_s = 3.0 * pairs[-1][1] * dt + 1e-9 * d
    found = []
    if abs(t_num - total_time) > tol_t:
        found.append(f"time {total_time} vs integrated {t_num} (tol {tol_t})")
    for t, s in samples:
        if abs(distance_at(t) - s) > tol_s:
            found.append(f"at t={t}: {distance_at(t)} vs integrated {s} (tol {tol_s})")
            break
    return found


# --------------------------------------------------------------------------
# one segment against the integrator


@settings(max_examples=150, deadline=None)
@given(profile_pairs(), lengths)
def test_segment_agrees_with_integration(pairs, d):
    profile = Profile.from_pairs(pairs)
    found = mismatches(pairs, d, profile.segment_time(d), lambda t: profile.distance_at(d, t))
    assert not found, found


def _wrong_motion(pairs, d):
    """A plausible bug: brake at the last stage's acceleration throughout
    instead of mirroring the stages. Self-consistent (it still ends at rest at
    d); valid only for segments long enough to cruise."""
    profile = Profile.from_pairs(pairs)
    a_last, vmax = pairs[-1]
    t_ramp, s_ramp = profile.ramp_time, profile.ramp_distance
    t_brake, s_brake = vmax / a_last, vmax * vmax / (2 * a_last)
    t_cruise = (d - s_ramp - s_brake) / vmax
    assert t_cruise > 0
    total = t_ramp + t_cruise + t_brake

    def distance_at(t):
        if t <= t_ramp + t_cruise:
            return profile.distance_at(1e12, t) if t <= t_ramp else s_ramp + vmax * (t - t_ramp)
        back = min(total - t, t_brake)
        return d - (vmax * back - 0.5 * a_last * back * back)

    return total, distance_at


def test_integration_check_rejects_unmirrored_deceleration():
    pairs, d = [(2000.0, 200.0), (500.0, 400.0)], 2000.0
    total, distance_at = _wrong_motion(pairs, d)
    assert distance_at(total) == pytest.approx(d)  # the bug is subtle: it still arrives
    assert mismatches(pairs, d, total, distance_at)
    profile = Profile.from_pairs(pairs)
    assert not mismatches(pairs, d, profile.segment_time(d), lambda t: profile.distance_at(d, t))


# --------------------------------------------------------------------------
# laws of one segment


def _interesting_times(profile, d):
    """Times where branches switch (stage ends, mirror point) and their neighbours."""
    total = profile.segment_time(d)
    ta = min(profile.ramp_time, total / 2)
    marks = [*profile._times, ta, total - ta, total / 2, total]
    out = []
    for m in marks:
        out += [math.nextafter(m, -math.inf), m, math.nextafter(m, math.inf)]
        out += [total - m]
    return [t for t in out if 0.0 <= t <= total]


@settings(max_examples=200, deadline=None)
@given(profiles, lengths, st.lists(st.floats(0.0, 1.0), min_size=1, max_size=30))
def test_time_symmetry(profile, d, fractions):
    total = profile.segment_time(d)
    for t in [f * total for f in fractions] + _interesting_times(profile, d):
        assert profile.distance_at(d, t) + profile.distance_at(d, total - t) == pytest.approx(d, abs=1e-9 * (1 + d))
        assert profile.velocity_at(d, t) == pytest.approx(profile.velocity_at(d, total - t), rel=1e-6, abs=1e-6)


@settings(max_examples=200, deadline=None)
@given(profiles, lengths, st.lists(st.floats(-0.1, 1.1), min_size=1, max_size=40))
def test_monotone_bounded_nonnegative(profile, d, fractions):
    """Monotone to the last bit: rounding never moves a module backwards."""
    total = profile.segment_time(d)
    times = sorted([f * total for f in fractions] + _interesting_times(profile, d))
    positions = [profile.distance_at(d, t) for t in times]
    assert all(0.0 <= s <= d for s in positions)
    assert all(b >= a for a, b in zip(positions, positions[1:]))
    assert all(0.0 <= profile.velocity_at(d, t) <= profile.max_velocity for t in times)
    assert profile.distance_at(d, total) == d and profile.distance_at(d, 0.0) == 0.0


@settings(max_examples=100, deadline=None)
@given(st.floats(100.0, 10000.0), st.floats(5.0, 2000.0), lengths)
def test_single_stage_closed_form(a, v, d):
    profile = Profile.from_pairs([(a, v)])
    expected = d / v + v / a if d >= v * v / a else 2.0 * math.sqrt(d / a)
    assert profile.segment_time(d) == pytest.approx(expected, rel=1e-12)


@settings(max_examples=100, deadline=None)
@given(profiles, lengths, lengths)
def test_longer_segments_take_longer(profile, d1, d2):
    lo, hi = sorted((d1, d2))
    assert profile.segment_time(lo) <= profile.segment_time(hi)


@st.composite
def ranged_pairs(draw, max_stages: int = 3) -> list[tuple[float, float]]:
    """Profiles anywhere in the physical range (kinematics.ACCELERATION,
    VELOCITY), log-uniformly: from 1 mm/s and 1 mm/s^2 to 100 m/s and 100 g."""
    a_lo, a_hi = kin.ACCELERATION
    v_lo, v_hi = kin.VELOCITY
    speeds = sorted({10 ** draw(st.floats(math.log10(v_lo), math.log10(v_hi)))
                     for _ in range(draw(st.integers(1, max_stages)))})
    return [(min(a_hi, max(a_lo, 10 ** draw(st.floats(math.log10(a_lo), math.log10(a_hi))))),
             min(v_hi, max(v_lo, v))) for v in speeds]


@settings(max_examples=150, deadline=None)
@given(ranged_pairs(1), st.just(0.0) | st.floats(1e-12, 3e5))   # lengths of coordinates >= 0.5 mm apart are >= 1e-16
def test_closed_forms_are_exact_over_the_whole_range(pairs, d):
    """One stage over the whole range: the closed form of docs/design.md §4, to
    the last digits, and a time-symmetric, monotone, finite motion."""
    (a, v), = pairs
    profile = Profile.from_pairs(pairs)
    expected = d / v + v / a if d >= v * v / a else 2.0 * math.sqrt(d / a)
    total = profile.segment_time(d)
    assert math.isfinite(total) and total == pytest.approx(expected, rel=1e-12, abs=1e-300)
    times = [total * k / 16 for k in range(17)]
    positions = [profile.distance_at(d, t) for t in times]
    assert positions[0] == 0.0 and positions[-1] == d
    assert all(b >= p for p, b in zip(positions, positions[1:]))
    assert all(profile.distance_at(d, t) + profile.distance_at(d, total - t) == pytest.approx(d, abs=1e-9 * (1 + d))
               for t in times)


@settings(max_examples=40, deadline=None)
@given(ranged_pairs(), st.floats(1.0, 3e4))
def test_multistage_profiles_over_the_range_agree_with_integration(pairs, d):
    profile = Profile.from_pairs(pairs)
    found = mismatches(pairs, d, profile.segment_time(d), lambda t: profile.distance_at(d, t))
    assert not found, found


def test_the_issue_move_at_the_corners_of_the_range():
    """565.7 mm: 1e308-sized profiles gave 2.0 s; inside the range the times are the closed forms."""
    d = 565.7
    assert Profile.from_pairs([(1.0, 1.0)]).segment_time(d) == pytest.approx(d / 1.0 + 1.0 / 1.0, rel=1e-15)
    assert Profile.from_pairs([(1e6, 1e5)]).segment_time(d) == pytest.approx(2.0 * math.sqrt(d / 1e6), rel=1e-15)


@pytest.mark.parametrize("pair", [(1e-308, 1e-308), (1e308, 1e308), (0.99, 100), (2000, 1e5 + 1), (10 ** 400, 5)])
def test_profiles_outside_the_range_are_refused(pair):
    with pytest.raises(ProfileError, match="must be between"):
        Profile.from_pairs([pair])


def test_zero_length_segment_takes_no_time():
    profile = Profile.from_pairs([(1000, 100)])
    assert profile.segment_time(0.0) == 0.0
    assert profile.distance_at(0.0, 1.0) == 0.0 and profile.velocity_at(0.0, 0.0) == 0.0


@pytest.mark.parametrize("d", [-1.0, math.nan, math.inf])
def test_impossible_segment_lengths_refused(d):
    with pytest.raises(KinematicsError):
        Profile.from_pairs([(1000, 100)]).segment_time(d)


def test_worked_example():
    """The scenario format's example profile, by hand: S_2 = 40 + 240 mm, T_2 = 0.6 s."""
    profile = Profile.from_pairs([[2000, 400], [1000, 800]])
    assert profile.ramp_distance == pytest.approx(280.0)
    assert profile.segment_time(1000.0) == pytest.approx(1.2 + 440.0 / 800.0)
    assert profile.segment_time(80.0) == pytest.approx(0.4)  # turns back exactly at v_1


# --------------------------------------------------------------------------
# paths


def _lengths_of(points):
    return [math.dist(p, q) for p, q in zip(points, points[1:])]


def _boundaries(profile, points):
    """Start time of each via point, accumulated the way path_time adds."""
    out, t = [0.0], 0.0
    for d in _lengths_of(points):
        t += profile.segment_time(d)
        out.append(t)
    return out


@settings(max_examples=150, deadline=None)
@given(profiles, paths())
def test_path_time_is_the_sum_and_vias_are_reached(profile, points):
    times = _boundaries(profile, points)
    assert kin.path_time(profile, points) == pytest.approx(sum(profile.segment_time(d) for d in _lengths_of(points)))
    for t, p in zip(times, points):
        assert kin.position_at(profile, points, t) == pytest.approx(p, abs=1e-6)
    assert kin.position_at(profile, points, times[-1] + 1.0) == points[-1]
    assert kin.position_at(profile, points, -1.0) == points[0]


@settings(max_examples=150, deadline=None)
@given(profiles, paths(), st.floats(-0.1, 1.1))
def test_segment_index_and_remaining_path(profile, points, fraction):
    total = kin.path_time(profile, points)
    t = fraction * total
    i = kin.segment_index_at(profile, points, t)
    times = _boundaries(profile, points)
    assert i == len(points) - 1 or times[i] <= t < times[i + 1] or (t < 0 and i == 0)
    rest = kin.remaining_path(profile, points, t)
    assert rest[0] == kin.position_at(profile, points, t)
    assert rest[-1] == points[-1]
    assert list(rest[1:]) == points[len(points) - len(rest) + 1:]
    travelled = sum(_lengths_of(points[: i + 1])) + math.dist(points[min(i, len(points) - 1)], rest[0])
    assert sum(_lengths_of(rest)) == pytest.approx(sum(_lengths_of(points)) - travelled, abs=1e-6)
    # Restarting from rest is never quicker than finishing the motion under way,
    # so sweeping a moving obstacle along `rest` from rest is conservative.
    assert kin.path_time(profile, rest) >= kin.remaining_time(profile, points, t) - 1e-9


@settings(max_examples=100, deadline=None)
@given(profiles, paths())
def test_remaining_path_time_at_via_points(profile, points):
    """At a via point the module is at rest, so the rest of the path takes exactly the rest of the time."""
    total = kin.path_time(profile, points)
    for t in _boundaries(profile, points):
        rest = kin.remaining_path(profile, points, t)
        assert kin.path_time(profile, rest) == pytest.approx(total - t, abs=1e-9 * (1 + total))
        assert kin.remaining_time(profile, points, t) == pytest.approx(total - t, abs=1e-9 * (1 + total))


@settings(max_examples=100, deadline=None)
@given(profiles, paths(), st.floats(-100.0, 100.0), st.lists(st.floats(-0.1, 1.1), max_size=10))
def test_motion_is_the_path_shifted_in_time(profile, points, start, fractions):
    motion = Motion(tuple(points), start, profile)
    assert motion.finish_time == pytest.approx(start + kin.path_time(profile, points))
    for f in fractions:
        t = start + f * (motion.finish_time - start)
        assert motion.position(t) == pytest.approx(kin.position_at(profile, points, t - start), abs=1e-6)
        assert motion.done(t) == (t >= motion.finish_time)
        assert motion.remaining(t)[0] == motion.position(t)
    assert motion.position(motion.finish_time) == points[-1]
    assert motion.remaining(motion.finish_time) == (points[-1],)


@pytest.mark.parametrize("points", [(), ((0, 0), (1,)), ((0, 0), (math.nan, 0)), ((0, 0), ("1", 2)), ((True, 0),)])
def test_motion_refuses_bad_points(points):
    with pytest.raises(KinematicsError):
        Motion(points, 0.0, Profile.from_pairs([(1000, 100)]))


def test_empty_path_refused_by_path_functions():
    profile = Profile.from_pairs([(1000, 100)])
    for call in (kin.path_time, lambda p, pts: kin.position_at(p, pts, 0.0)):
        with pytest.raises(KinematicsError):
            call(profile, [])


# --------------------------------------------------------------------------
# validation


@pytest.mark.parametrize(
    ("pairs", "field"),
    [
        ([], "profile"),
        ("fast", "profile"),
        (None, "profile"),
        ({"a": 1}, "profile"),
        ([[1000, 100], 5], "profile[1]"),
        ([[1000, 100, 3]], "profile[0]"),
        ([[1000]], "profile[0]"),
        (["ab"], "profile[0]"),
        ([[0, 100]], "profile[0][0]"),
        ([[-5, 100]], "profile[0][0]"),
        ([[1000, 0]], "profile[0][1]"),
        ([[1000, -1]], "profile[0][1]"),
        ([[math.nan, 100]], "profile[0][0]"),
        ([[1000, math.inf]], "profile[0][1]"),
        ([[1000, 100], [500, -math.inf]], "profile[1][1]"),
        ([[True, 100]], "profile[0][0]"),
        ([[1000, "100"]], "profile[0][1]"),
        ([[1000, None]], "profile[0][1]"),
        ([[1000, 100], [500, 100]], "profile[1][1]"),
        ([[1000, 100], [500, 300], [200, 250]], "profile[2][1]"),
    ],
)
def test_bad_profiles_refused(pairs, field):
    with pytest.raises(ProfileError) as caught:
        Profile.from_pairs(pairs)
    assert caught.value.field == field
    assert isinstance(caught.value, TetherError)


def test_profile_error_uses_the_callers_field():
    with pytest.raises(ProfileError) as caught:
        Profile.from_pairs([[1000, 100], [0, 200]], field="modules[3].profile")
    assert caught.value.field == "modules[3].profile[1][0]"
    assert caught.value.value == 0


def test_direct_construction_validates_too():
    with pytest.raises(ProfileError):
        Profile(((1000.0, 200.0), (1000.0, 100.0)))
    assert Profile.from_pairs([[1000, 100]]) == Profile(((1000.0, 100.0),))


def test_kinematics_is_pure():
    """model/ has no I/O, clock or threads: only these imports are allowed."""
    allowed = {"__future__", "math", "numbers", "bisect", "collections.abc", "dataclasses", "tether.model.errors"}
    tree = ast.parse(Path(kin.__file__).read_text())
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert imported <= allowed, imported - allowed
