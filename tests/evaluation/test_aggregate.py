"""Suite aggregates on hand-made rooms: counts, and medians and 90th percentiles of the ratios."""

from __future__ import annotations

import pytest

from components.evaluation.reports.aggregate import AGGREGATE_FIELDS, aggregate, aggregate_metrics, percentile


def _p(planner, distance, rotations, cleaned=1.0, coverage=1.0, collisions=0.0, capped=0, episodes=1):
    return {"planner": planner, "episodes": episodes, "cleaned_all": cleaned, "coverage": coverage, "steps": 0.0,
            "distance_m": distance, "rotations": rotations, "collisions": collisions, "revisits": 0.0,
            "capped": capped}


ROOMS = [
    {"map": "a", "lower_bound_m": 10.0,
     "planners": [_p("zigzag", 12, 10), _p("tour", 11, 12), _p("policy", 15, 5, collisions=2)]},
    # tour leaves room b dirty, so the best classical there is zigzag's 22 m, not tour's 21 m
    {"map": "b", "lower_bound_m": 20.0,
     "planners": [_p("zigzag", 22, 20), _p("tour", 21, 30, cleaned=0.0, coverage=0.9),
                  _p("policy", 44, 40, cleaned=0.5, coverage=0.9, collisions=3.5, capped=1, episodes=2)]},
    # a one-tile room: no ratio has a reference, so it is left out of every ratio
    {"map": "c", "lower_bound_m": 0.0, "planners": [_p("zigzag", 0, 0), _p("tour", 0, 0), _p("policy", 0, 0)]},
    {"map": "d", "lower_bound_m": 5.0, "planners": [_p("zigzag", 5, 4), _p("tour", 5, 6), _p("policy", 6, 2)]},
]


def test_percentile__interpolates_between_ranks():
    assert percentile([4.0, 1.0, 3.0, 2.0], 50) == 2.5
    assert percentile([1.0, 2.0, 3.0, 4.0], 90) == pytest.approx(3.7)
    assert percentile([7.0], 90) == 7.0 and percentile([], 50) is None
    with pytest.raises(ValueError, match="expected a percentile in 0..100, got 101"):
        percentile([1.0], 101)


def test_aggregate__counts_and_exact_medians_and_p90s():
    zigzag, tour, policy = aggregate(ROOMS)
    assert list(policy) == list(AGGREGATE_FIELDS)
    assert [zigzag["planner"], tour["planner"], policy["planner"]] == ["zigzag", "tour", "policy"]
    assert policy["rooms"] == 4 and policy["rooms_cleaned"] == 3 and policy["capped"] == 1
    assert policy["collisions"] == 2 + 7 and policy["coverage_mean"] == pytest.approx(0.975)
    exact = {  # policy: a 1.5/1.25/0.5/(15/11), b 2.2/2/2/2, d 1.2/1.2/0.5/1.2
        "distance_vs_bound": (1.5, 1.5 + 0.8 * 0.7),
        "distance_vs_zigzag": (1.25, 1.25 + 0.8 * 0.75),
        "rotations_vs_zigzag": (0.5, 0.5 + 0.8 * 1.5),
        "distance_vs_best_classical": (15 / 11, 15 / 11 + 0.8 * (2.0 - 15 / 11)),
    }
    for ratio, (median, p90) in exact.items():
        assert policy[f"{ratio}_median"] == pytest.approx(median, rel=1e-12), ratio
        assert policy[f"{ratio}_p90"] == pytest.approx(p90, rel=1e-12), ratio
    assert zigzag["distance_vs_zigzag_median"] == zigzag["distance_vs_zigzag_p90"] == 1.0
    # tour: a 11/11, b 21/22 (shorter than the best, as it gave up), d 5/5
    assert tour["rooms_cleaned"] == 3 and tour["capped"] == 0
    assert tour["distance_vs_best_classical_median"] == tour["distance_vs_best_classical_p90"] == 1.0


def test_aggregate__without_zigzag_its_ratios_are_none_and_left_out_of_metrics():
    rooms = [dict(r, planners=[p for p in r["planners"] if p["planner"] != "zigzag"]) for r in ROOMS]
    (tour, policy) = aggregate(rooms)
    assert policy["distance_vs_zigzag_median"] is None and policy["rotations_vs_zigzag_p90"] is None
    assert policy["distance_vs_bound_median"] == pytest.approx(1.5)
    metrics = aggregate_metrics([policy])
    assert metrics["suite/policy/rooms_cleaned"] == 3.0 and "suite/policy/distance_vs_zigzag_median" not in metrics
    with pytest.raises(ValueError, match="expected at least one room"):
        aggregate([])
