"""Stopping criteria of the route search."""

import time

from dronemule import MaxIterations, MaxRuntime, MultipleCriteria, NoImprovement, Problem, solve


def test_max_iterations_counts_calls():
    stop = MaxIterations(3)
    assert [stop(1.0) for _ in range(5)] == [False, False, False, True, True]


def test_no_improvement_and_multiple():
    stop = NoImprovement(2)
    assert [stop(x) for x in (5.0, 4.0, 4.0, 4.0)] == [False, False, False, True]
    both = MultipleCriteria([MaxIterations(10), NoImprovement(1)])
    assert both(3.0) is False and both(3.0) is True


def test_max_runtime_starts_on_first_call():
    stop = MaxRuntime(0.05)
    assert stop.remaining() == 0.05 and stop(1.0) is False
    time.sleep(0.06)
    assert stop(1.0) is True and stop.remaining() == 0.0


def test_solve_accepts_a_criterion():
    pr = Problem.from_points([[0.0, 50.0], [60.0, -40.0], [120.0, 30.0]], 10.0, (0, 0), (150, 0))
    res = solve(pr, "best", stop=NoImprovement(20), seed=2)
    assert res.feasible and res.length <= solve(pr, "exact").length * (1 + 1e-12)


def test_protocol_start_is_idempotent_and_remaining_is_inf_without_clock():
    stop = MaxRuntime(5.0)
    stop.start()
    first = stop.started_at
    stop.start()
    assert stop.started_at == first and 0.0 < stop.remaining() <= 5.0
    for crit in (MaxIterations(3), NoImprovement(3)):
        crit.start()
        assert crit.remaining() == float("inf")
    both = MultipleCriteria([MaxIterations(3), MaxRuntime(7.0)])
    assert both.remaining() == 7.0
    both.start()
    assert both.remaining() <= 7.0


def test_time_and_iteration_limit_together_keep_the_start_tour_local_search():
    """Regression: with MultipleCriteria the centre tour's 2-opt was skipped (no ``seconds``).

    With zero iterations the result is the start tour; a generous time limit beside the
    iteration limit must not change it.
    """
    import numpy as np

    rng = np.random.default_rng(5)
    pr = Problem.from_points(rng.uniform(0, 1000, (150, 2)), 12.0, (0, 0), None)
    only_it = solve(pr, "best", stop=MaxIterations(0), seed=3)
    both = solve(pr, "best", stop=MultipleCriteria([MaxRuntime(600.0), MaxIterations(0)]), seed=3)
    assert both.length == only_it.length
    assert np.array_equal(both.path, only_it.path)
