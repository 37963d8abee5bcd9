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
