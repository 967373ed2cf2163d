"""The order-free travel bound of the throughput benchmark against brute force."""

from __future__ import annotations

import itertools
import math
import random

from tether.model.kinematics import Profile
from bench.bounds import travel_bound

PROFILE = Profile.from_pairs([[2000, 400], [1000, 800]])


def best_order(start, dests) -> float:
    return min((sum(PROFILE.segment_time(math.dist(a, b)) for a, b in zip((start,) + perm, perm))
                for perm in itertools.permutations(dests)), default=0.0)


def test_never_above_the_best_order_and_close_to_it():
    ratios = []
    for seed in range(150):
        rng = random.Random(seed)
        start = (rng.uniform(0, 600), rng.uniform(0, 400))
        dests = [(rng.uniform(0, 600), rng.uniform(0, 400)) for _ in range(rng.randint(0, 7))]
        exact = best_order(start, tuple(dests))
        bound = travel_bound(PROFILE.segment_time, start, dests)
        assert bound <= exact + 1e-6, (seed, bound, exact)
        if exact > 0:
            ratios.append(bound / exact)
    assert sum(ratios) / len(ratios) > 0.9      # a useful bound, not merely a valid one


def test_a_line_of_points_is_bounded_exactly():
    dests = [(100.0 * k, 0.0) for k in range(1, 6)]
    exact = 5 * PROFILE.segment_time(100.0)
    assert abs(travel_bound(PROFILE.segment_time, (0.0, 0.0), dests) - exact) < 1e-6 * exact
