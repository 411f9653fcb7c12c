"""The one ranking of a study: statistic over the seeds, the range beside it, tie / no clear winner / best."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from pipeline.study.ranking import number, rank

FRAMES = number(0)


def test_rank__overlapping_ranges_are_no_clear_winner_and_name_the_overlap():
    r = rank({"all": [278528, 262144, 301056], "no_es": [290000, 400000, math.inf], "no_rs": [600000, 700000, 650000]},
             what="variant", quantity="frames to solve", fmt=FRAMES)
    assert r.verdict == "no clear winner" and r.best == ["all", "no_es"]
    assert r.sentence == ("No clear winner: variant all has the best median frames to solve (278,528), but its range "
                          "over the seeds (262,144 to 301,056) overlaps that of no_es.")
    assert r.rows() == [["1", "all", "278,528", "262,144 to 301,056", "3", "278,528, 262,144, 301,056"],
                        ["2", "no_es", "400,000", "290,000 to never", "3", "290,000, 400,000, never"],
                        ["3", "no_rs", "650,000", "600,000 to 700,000", "3", "600,000, 700,000, 650,000"]]
    assert r.lines()[0] == "1. all: median 278,528, range 262,144 to 301,056 (3 seeds)"


def test_rank__ranges_clear_of_each_other_name_a_best():
    r = rank({"a": [1.0, 1.1], "b": [1.3, 1.4]}, what="variant", quantity="objective")
    assert r.verdict == "best" and r.best == ["a"]
    assert r.sentence == ("Best: variant a has the best median objective (1.050); its range over the seeds (1.000 to "
                          "1.100) is clear of every other.")


def test_rank__equal_values_are_a_tie_sharing_a_place():
    # The ablation: no_rs-s0 and all-s0 had the same objective to 16 digits, ranked 4th and 5th.
    r = rank({"no_rs": [0.5000000000000001], "all": [0.5], "no_es": [0.7]}, what="variant", quantity="objective")
    assert r.verdict == "tie" and r.best == ["no_rs", "all"]
    assert [row[0] for row in r.rows()] == ["=1", "=1", "3"]
    assert r.sentence == "A tie: no_rs, all share the best median objective, 0.500."


def test_rank__a_single_seed_shows_no_spread_so_no_winner_is_claimed():
    r = rank({"a": [1.0], "b": [1.3]}, what="variant", quantity="objective")
    assert r.verdict == "no clear winner" and "rest on a single seed" in r.sentence


def test_rank__never_solved_everywhere_is_no_winner_and_reads_never():
    r = rank({"a": [math.inf, math.inf], "b": [math.inf]}, what="variant", quantity="frames to solve", fmt=FRAMES)
    assert r.verdict == "no clear winner" and r.rows()[0][2] == "never" and r.rows()[0][3] == "never"
    assert r.metrics() == {}  # no finite number to log
    assert r.as_dict()["entries"][0]["centre"] is None  # JSON: infinity is null


def test_rank__the_mean_and_higher_is_better_and_things_apart():
    r = rank({"a": [0.2, 0.4], "b": [0.9, 0.95]}, what="variant", quantity="coverage", statistic="mean",
             lower_is_better=False, apart={"original": "not run"})
    assert [e.name for e in r.entries] == ["b", "a"] and r.entries[0].centre == pytest.approx(0.925)
    assert r.apart == (("original", "not run"),) and r.title.endswith("(mean and range over seeds; higher is better)")
    assert r.metrics()["answer/coverage/b/mean"] == pytest.approx(0.925)


def test_rank__refuses_nan_and_an_unknown_statistic():
    with pytest.raises(ValueError, match="expected numbers"):
        rank({"a": [float("nan")]}, what="variant", quantity="x")
    with pytest.raises(ValueError, match="statistic: expected one of"):
        rank({"a": [1.0]}, what="variant", quantity="x", statistic="mode")


@given(st.dictionaries(st.sampled_from("abcdef"), st.lists(st.floats(0, 10, allow_nan=False), min_size=1, max_size=4),
                       min_size=1))
def test_rank__properties_order_places_and_verdict(values):
    r = rank(values, what="v", quantity="x")
    centres = [e.centre for e in r.entries]
    assert all(a <= b or math.isclose(a, b, rel_tol=1e-8) for a, b in zip(centres, centres[1:]))
    assert {e.name for e in r.entries} == set(values)
    assert all(e.low <= e.centre <= e.high for e in r.entries)
    assert r.entries[0].place == 1 and all(a.place <= b.place for a, b in zip(r.entries, r.entries[1:]))
    if r.verdict == "best":  # a best is clear of every other range, on more than one seed
        best = r.entries[0]
        assert len(best.values) > 1 and all(e.low > best.high for e in r.entries[1:])
