"""Lemma 7, the kinematic profile (§7; model/kinematics.py ``Profile``).

The profile's formulas are restated branch for branch over a backend
(prefix sums T_k, S_k; the acceleration curve A(t) with its per-stage
clamps; its inverse with the cancellation-free root
tau = 2h / (v + sqrt(v^2 + 2 a h)); the phases t_a, t_c; segment_time,
distance_at, velocity_at). For z3 a square root is a fresh Real s with
s >= 0 and s*s = arg. tests/test_proofs.py evaluates the same functions on
floats against Profile. Proved for a one-stage and a two-stage profile
(symbolic a_i > 0, 0 < v_1 < v_2, any d >= 0):

- ``equations_of_motion``: A(0) = 0 and, in stage k, A(T_{k-1} + tau) =
  A(T_{k-1}) + v_{k-1} tau + a_k tau^2 / 2 with speed v_{k-1} + a_k tau for
  0 <= tau <= t_k (so position and speed are continuous at the stage ends),
  then A grows at v_n: A is the motion the profile commands;
- ``reach``: t_a, t_c >= 0, the two halves meet at the mirror
  point (A(t_a + t_c) = d - A(t_a)), a segment that does not cruise turns
  exactly at the midpoint (A(t_a) = d/2), and distance_at(d, T) = d;
- ``velocity``: 0 <= velocity_at(d, t) <= v_n for every t;
- ``ramp_monotone``: 0 <= u1 <= u2 gives 0 <= A(u1) <= A(u2);
- ``monotone`` (composed): for *any* ramp A with A(0) = 0 that is
  nondecreasing (ramp_monotone) and meets its mirror image (reach), and any
  t_a, t_c >= 0, distance_at's formula is nondecreasing in t and stays in
  [0, d] (never passes d). A is an uninterpreted function there, so this
  part holds for any number of stages;
- ``clamps_inert``: over the reals the code's rounding guards (the stage
  clamps of A and of its inverse, the velocity clamp, the cap at the mirror
  point) never change a value;
- ``closed_form`` (one stage): segment_time = d/v + v/a when d >= v^2/a,
  else T >= 0 with T^2 = 4 d / a, i.e. T = 2 sqrt(d/a).

Not proved: that no other motion within the profile's limits is faster (the
"minimum" is the profile's own time-symmetric motion, as §7 defines it).
"""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # pragma: no cover - run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import z3

from proofs.common import PY, Z3, Check, Sqrt, main, py_sqrt


def prefix(pairs, drop_stage_distance: int | None = None):
    """Profile.__post_init__: (accels, speeds, times, dists) with v_0 = T_0 = S_0 = 0."""
    accels = [a for a, _ in pairs]
    speeds, times, dists = [0.0], [0.0], [0.0]
    for i, (a, v) in enumerate(pairs):
        v0 = speeds[-1]
        times.append(times[-1] + (v - v0) / a)
        step = (v - v0) * (v + v0) / (2.0 * a)
        dists.append(dists[-1] + (0.0 if i == drop_stage_distance else step))
        speeds.append(v)
    return accels, speeds, times, dists


def ramp_distance_at(P, t, B=PY, clamp=True, from_end=False):
    """Profile._ramp_distance_at for t >= 0: stage k where T_{k-1} <= t < T_k, else cruising.

    ``from_end`` is a wrong twin: tau measured from the stage's end.
    """
    accels, speeds, times, dists = P
    res = dists[-1] + speeds[-1] * (t - times[-1])
    for k in range(len(accels), 0, -1):
        tau = t - times[k] if from_end else t - times[k - 1]
        s = dists[k - 1] + (speeds[k - 1] + 0.5 * accels[k - 1] * tau) * tau
        if clamp:
            s = B.min(B.max(s, dists[k - 1]), dists[k])
        res = B.ite(t < times[k], s, res)
    return res


def ramp_velocity_at(P, t, B=PY, clamp=True):
    accels, speeds, times, _ = P
    res = speeds[-1]
    for k in range(len(accels), 0, -1):
        v = speeds[k - 1] + accels[k - 1] * (t - times[k - 1])
        res = B.ite(t < times[k], B.min(v, speeds[k]) if clamp else v, res)
    return res


def ramp_time_to(P, s, B=PY, sqrt=py_sqrt, clamp=True, two=2.0):
    """Profile._ramp_time_to for 0 <= s: stage k where S_{k-1} <= s < S_k, else T_n."""
    accels, speeds, times, dists = P
    res = times[-1]
    for k in range(len(accels), 0, -1):
        h, v0, a = s - dists[k - 1], speeds[k - 1], accels[k - 1]
        tau = B.ite(h > 0.0, B.div(2.0 * h, v0 + sqrt(v0 * v0 + two * a * h)), 0.0)
        val = B.min(times[k - 1] + tau, times[k]) if clamp else times[k - 1] + tau
        res = B.ite(s < dists[k], val, res)
    return res


def phases(P, d, B=PY, sqrt=py_sqrt, clamp=True, cruise_factor=2.0, two=2.0):
    """Profile._phases: (t_a, t_c)."""
    _, speeds, times, dists = P
    cruise = d >= 2.0 * dists[-1]
    ta = B.ite(cruise, times[-1], ramp_time_to(P, 0.5 * d, B, sqrt, clamp, two))
    tc = B.ite(cruise, (d - cruise_factor * dists[-1]) / speeds[-1], 0.0)
    return ta, tc


def segment_time(P, d, B=PY, sqrt=py_sqrt, **kw):
    ta, tc = phases(P, d, B, sqrt, **kw)
    return 2.0 * ta + tc


def distance_at(P, d, t, B=PY, sqrt=py_sqrt, clamp=True, mirror=True, ph=None, ramp=None, **kw):
    """Profile.distance_at (``ph``: the phases (t_a, t_c), if already at hand;
    ``ramp``: A itself, e.g. an uninterpreted function)."""
    ta, tc = phases(P, d, B, sqrt, clamp, **kw) if ph is None else ph
    A = (lambda u: ramp_distance_at(P, u, B, clamp)) if ramp is None else ramp
    total = 2.0 * ta + tc
    back = total - t
    decel = d - A(back) if mirror else A(back)
    before = A(t)
    if clamp:
        before = B.min(before, d - A(ta))
    return B.ite(t <= 0.0, 0.0, B.ite(t >= total, d, B.ite(back < ta, decel, before)))


def velocity_at(P, d, t, B=PY, sqrt=py_sqrt, clamp=True, linear_decel=False):
    """Profile.velocity_at; ``linear_decel`` is a wrong twin (brake at a_n from v_n)."""
    ta, tc = phases(P, d, B, sqrt, clamp)
    total = 2.0 * ta + tc
    back = total - t
    if linear_decel:
        _, speeds, _, _ = P
        v = B.ite(back < ta, P[1][-1] - P[0][-1] * (t - (ta + tc)), ramp_velocity_at(P, t, B, clamp))
    else:
        v = ramp_velocity_at(P, B.ite(back < ta, back, t), B, clamp)
    return B.ite(B.or_(t <= 0.0, t >= total), 0.0, v)


def _profile(n: int):
    pairs = [(z3.Real(f"a{i + 1}"), z3.Real(f"v{i + 1}")) for i in range(n)]
    prem = [a > 0 for a, _ in pairs] + [pairs[0][1] > 0] + [pairs[i][1] > pairs[i - 1][1] for i in range(1, n)]
    return pairs, prem


def _regions(P, ta, tc, t, tag):
    """Where t lies in a segment: each accelerating stage, cruising, each mirrored stage, outside."""
    _, _, times, _ = P
    n = len(times) - 1
    total = 2 * ta + tc
    back = total - t
    out = [(f"{tag}<=0", t <= 0), (f"{tag}>=T", t >= total)]
    inside = z3.And(t > 0, t < total)
    for k in range(1, n + 1):
        out.append((f"{tag} accel {k}", z3.And(inside, back >= ta, times[k - 1] <= t, t < times[k])))
        out.append((f"{tag} decel {k}", z3.And(inside, back < ta, times[k - 1] <= back, back < times[k])))
    out.append((f"{tag} cruise", z3.And(inside, back >= ta, t >= times[n])))
    out.append((f"{tag} decel cruise", z3.And(inside, back < ta, back >= times[n])))
    return out


def _lemmas(n: int) -> list[Check]:
    pairs, prem = _profile(n)
    P = prefix(pairs)
    d, t, t1, t2, tau = z3.Reals("d t t1 t2 tau")
    base = prem + [d >= 0]
    tag = f"{n} stage{'s' if n > 1 else ''}"
    accels, speeds, times, dists = P
    sq = Sqrt("s")
    ta, tc = phases(P, d, Z3, sq)
    ta_raw, _ = phases(P, d, Z3, sq, clamp=False)
    A = lambda u, Q=P: ramp_distance_at(Q, u, Z3)
    V = lambda u, Q=P: ramp_velocity_at(Q, u, Z3)
    T = 2 * ta + tc
    turn = [("cruise", d >= 2 * dists[-1])] + [
        (f"turn in stage {k}", z3.And(2 * dists[k - 1] <= d, d < 2 * dists[k])) for k in range(1, n + 1)]

    def motion(Q):
        """A follows the equations of motion: constant a_k in stage k, v_n after, continuous."""
        a_, v_, T_, _ = Q
        parts = []
        for k in range(1, n + 1):
            in_stage = z3.And(0 <= tau, tau <= (v_[k] - v_[k - 1]) / a_[k - 1])
            parts.append(z3.Implies(in_stage, z3.And(
                A(T_[k - 1] + tau, Q) == A(T_[k - 1], Q) + v_[k - 1] * tau + a_[k - 1] * tau * tau / 2,
                V(T_[k - 1] + tau, Q) == v_[k - 1] + a_[k - 1] * tau)))
        parts.append(z3.Implies(tau >= 0, z3.And(A(T_[n] + tau, Q) == A(T_[n], Q) + v_[n] * tau,
                                                 V(T_[n] + tau, Q) == v_[n])))
        return z3.And(A(0, Q) == 0, *parts)

    reach = z3.And(ta >= 0, tc >= 0, A(ta + tc) == d - A(ta), z3.Implies(tc == 0, A(ta) == d / 2),
                   distance_at(P, d, T, Z3, sq) == d)
    v_t = velocity_at(P, d, t, Z3, sq)
    velocity = z3.And(0 <= v_t, v_t <= speeds[-1])
    # A is nondecreasing and starts at 0; kinematics.monotone (generic) takes it from here.
    u1, u2 = z3.Reals("u1 u2")
    ramp_mono = z3.Implies(z3.And(0 <= u1, u1 <= u2), z3.And(0 <= A(u1), A(u1) <= A(u2)))
    ramp_down = ramp_distance_at(P, u1, Z3, clamp=False, from_end=True), ramp_distance_at(P, u2, Z3, clamp=False,
                                                                                       from_end=True)
    stage = lambda u, tagu: ([(f"{tagu} stage {k}", z3.And(times[k - 1] <= u, u < times[k])) for k in range(1, n + 1)]
                             + [(f"{tagu} cruise", u >= times[n]), (f"{tagu} < 0", u < 0)])
    ramp_cases = [(f"{l1}; {l2}", z3.And(c1, c2)) for l1, c1 in stage(u1, "u1") for l2, c2 in stage(u2, "u2")]
    ta_bound = z3.And(ta <= times[-1])
    def inert_for(Q, sqq):
        tq, tcq = phases(Q, d, Z3, sqq)
        tq_raw, _ = phases(Q, d, Z3, sqq, clamp=False)
        return z3.And(
            tq == tq_raw,
            z3.Implies(t >= 0, A(t, Q) == ramp_distance_at(Q, t, Z3, clamp=False)),
            z3.Implies(t >= 0, V(t, Q) == ramp_velocity_at(Q, t, Z3, clamp=False)),
            z3.Implies(z3.And(0 <= t, t <= tq + tcq), A(t, Q) <= d - A(tq, Q)))
    inert = inert_for(P, sq)
    v_w = velocity_at(P, d, t, Z3, sq, linear_decel=True)
    base = base + sq.premises   # every root of sq is taken by now (the same arguments recur)
    out = [
        Check("kinematics.equations_of_motion", prem, motion(P), note=tag),
        Check("kinematics.reach", base, z3.And(reach, ta_bound), note=tag, cases=turn),
        Check("kinematics.velocity", base, velocity, note=tag, cases=turn),
        Check("kinematics.ramp_monotone", prem, ramp_mono, note=tag, cases=ramp_cases),
        Check("kinematics.clamps_inert", base, inert, note=tag, cases=turn),
    ]
    # Wrong twins.
    for name, kw in (("twin_cruise_from_one_ramp", {"cruise_factor": 1.0}), ("twin_root_without_2", {"two": 1.0})):
        sqw = Sqrt("w")
        taw, tcw = phases(P, d, Z3, sqw, **kw)
        claim = z3.And(A(taw + tcw) == d - A(taw), z3.Implies(tcw == 0, A(taw) == d / 2))
        out.append(Check(f"kinematics.{name}", base + sqw.premises, claim,   # the lemma's premises, and its roots'
                         twin_of="kinematics.reach", note=tag))
    out.append(Check("kinematics.twin_ramp_from_stage_end", prem,
                     z3.Implies(z3.And(0 <= u1, u1 <= u2), z3.And(0 <= ramp_down[0], ramp_down[0] <= ramp_down[1])),
                     twin_of="kinematics.ramp_monotone", note=tag))
    if n == 2:
        out.append(Check("kinematics.twin_missing_stage", prem, motion(prefix(pairs, drop_stage_distance=1)),
                         twin_of="kinematics.equations_of_motion", note=tag))
        sqm = Sqrt("m")
        missing_inert = inert_for(prefix(pairs, drop_stage_distance=1), sqm)
        out.append(Check("kinematics.twin_missing_stage_clamps", base + sqm.premises, missing_inert,
                         twin_of="kinematics.clamps_inert", note=tag))
        vw = v_w
        out.append(Check("kinematics.twin_linear_braking", base, z3.And(0 <= vw, vw <= speeds[-1]),
                         twin_of="kinematics.velocity", note=tag))
    return out


def closed_form_1(P, d, T, B=Z3):
    """The one-stage minimum time: d/v + v/a when d >= v^2/a, else 2 sqrt(d/a) (as T^2 = 4d/a)."""
    (a,), (_, v), _, _ = P[0], P[1], P[2], P[3]
    return z3.If(d >= v * v / a, T == d / v + v / a, z3.And(T >= 0, T * T == 4 * d / a))


def _monotone() -> list[Check]:
    """distance_at is monotone and stays in [0, d] for *any* ramp A that starts at 0,
    is nondecreasing (kinematics.ramp_monotone) and meets its mirror image
    (kinematics.reach: A(t_a + t_c) = d - A(t_a)); the number of stages does not matter."""
    F = z3.Function("A", z3.RealSort(), z3.RealSort())
    d, t1, t2, ta, tc, u1, u2 = z3.Reals("d t1 t2 ta tc u1 u2")
    prem = [d >= 0, ta >= 0, tc >= 0, F(0) == 0, F(ta + tc) == d - F(ta),
            z3.ForAll([u1, u2], z3.Implies(z3.And(0 <= u1, u1 <= u2), z3.And(0 <= F(u1), F(u1) <= F(u2))))]

    def claim(**kw):
        p1 = distance_at(None, d, t1, Z3, ph=(ta, tc), ramp=F, **kw)
        p2 = distance_at(None, d, t2, Z3, ph=(ta, tc), ramp=F, **kw)
        return z3.Implies(z3.And(0 <= t1, t1 <= t2), z3.And(p1 <= p2, 0 <= p1, p1 <= d))
    return [Check("kinematics.monotone", prem, claim(), note="any ramp with ramp_monotone + reach"),
            Check("kinematics.twin_no_mirror", prem, claim(mirror=False), twin_of="kinematics.monotone")]


def checks() -> list[Check]:
    out = _lemmas(1) + _lemmas(2) + _monotone()
    pairs, prem = _profile(1)
    P = prefix(pairs)
    d = z3.Real("d")
    sq = Sqrt("s")
    T = segment_time(P, d, Z3, sq)
    (a, v), = pairs
    split = [("d >= v^2/a", d >= v * v / a), ("d < v^2/a", d < v * v / a)]
    out.append(Check("kinematics.closed_form", prem + [d >= 0] + sq.premises, closed_form_1(P, d, T),
                     note="1 stage", cases=split))
    wrong = z3.If(d >= v * v / a, T == d / v + v / (2 * a), z3.And(T >= 0, T * T == 4 * d / a))
    out.append(Check("kinematics.twin_half_ramp_time", prem + [d >= 0] + sq.premises, wrong,
                     twin_of="kinematics.closed_form", note="1 stage"))
    return out


if __name__ == "__main__":
    sys.exit(main(checks))
