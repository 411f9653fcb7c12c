"""A study's answer: what it varies, ranked over seeds, with the spread and a verdict said once.

:func:`rank` is the one function that ranks. A study hands it, per thing it varies (a
variant, an R, an algorithm, a size), one value per seed; it sorts them by the median (or
the mean, where that is the study's objective) and gives each its range over the seeds
(min-max). The verdict:

- **tie**: the best statistic is shared (equal values, to 9 digits);
- **no clear winner**: the best one's range overlaps another's, or a range rests on a single
  seed (one seed shows no spread to judge a gap by);
- **best**: otherwise: the best one's range is clear of every other range.

Every place that shows a study's answer prints this result: the parent run's description,
the printed summary, the study's figures and the Optuna study's user attributes (which
optuna-dashboard shows), so they say the same. A thing that could not be scored (a variant
whose zero-shot did not run) is listed apart with the reason, never ranked.
"""

from __future__ import annotations

import math
import re
import statistics
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

#: Statistics a ranking may sort by.
STATISTICS = {"median": statistics.median, "mean": statistics.fmean}
#: Values closer than this (relative) are the same value: a tie.
REL_TOL = 1e-9


def number(decimals: int = 3, infinite: str = "never") -> Callable[[float], str]:
    """A formatter: ``decimals`` places with thousands separators; an infinite value as ``infinite``."""
    def fmt(value: float) -> str:
        return infinite if math.isinf(value) else f"{value:,.{decimals}f}"
    return fmt


@dataclass(frozen=True)
class Entry:
    """One ranked thing: its seeds' values, their statistic and range, its place (ties share one)."""

    name: str
    values: tuple[float, ...]
    centre: float
    low: float
    high: float
    place: int = 0
    tied: bool = False


@dataclass(frozen=True)
class Ranking:
    """The ranking of one quantity over what a study varies (see the module docstring).

    Attributes:
        what: what is ranked (``variant``, ``R``, ``algorithm``).
        quantity: the ranked quantity, for reading (``frames to solve``).
        statistic: ``median`` or ``mean`` over the seeds.
        lower_is_better: the direction.
        entries: best first.
        apart: ``(name, why)`` of what could not be ranked.
        verdict: ``best``, ``tie``, ``no clear winner`` or ``none`` (nothing scored).
        sentence: the verdict in one sentence (the line every place shows).
        key: the ranking's part of a metric key (``frames_to_solve``; no map names in keys).
        fmt: how a value reads.
    """

    what: str
    quantity: str
    statistic: str
    lower_is_better: bool
    entries: tuple[Entry, ...]
    apart: tuple[tuple[str, str], ...]
    verdict: str
    sentence: str
    key: str = "answer"
    fmt: Callable[[float], str] = field(default=number(), compare=False, repr=False)

    @property
    def title(self) -> str:
        better = "lower" if self.lower_is_better else "higher"
        return f"{self.quantity} per {self.what} ({self.statistic} and range over seeds; {better} is better)"

    @property
    def best(self) -> list[str]:
        """The names the verdict is about: the best one, the tied ones, or those whose ranges overlap."""
        return [e.name for e in self.entries if e.place == 1 or (self.verdict == "no clear winner" and
                                                                 _overlaps(e, self.entries[0]))]

    @property
    def head(self) -> list[str]:
        return ["rank", self.what, self.statistic, "range", "seeds", "per seed"]

    def rows(self) -> list[list[str]]:
        """The table's cells, one row an entry, best first (a shared place reads ``=2``)."""
        return [[f"={e.place}" if e.tied else str(e.place), e.name, self.fmt(e.centre), self.span(e),
                 str(len(e.values)), ", ".join(self.fmt(v) for v in e.values)] for e in self.entries]

    def span(self, e: Entry) -> str:
        """An entry's range: ``low to high`` (one value when they are the same)."""
        return self.fmt(e.low) if e.low == e.high else f"{self.fmt(e.low)} to {self.fmt(e.high)}"

    def lines(self) -> list[str]:
        """One line an entry: ``1. all: median 278,528, range 262,144 to 301,056 (3 seeds)``."""
        return [f"{r[0]}. {r[1]}: {self.statistic} {r[2]}, range {r[3]} ({r[4]} seed{'s' if r[4] != '1' else ''})"
                for r in self.rows()]

    def metrics(self) -> dict[str, float]:
        """The entries' numbers as MLflow metrics (``answer/<key>/<name>/<statistic>``, ``/low``, ``/high``);
        finite only (a never-solved median has none)."""
        out = {}
        for e in self.entries:
            key = f"answer/{self.key}/{metric_name(e.name)}"
            out.update({f"{key}/{self.statistic}": e.centre, f"{key}/low": e.low, f"{key}/high": e.high})
        return {k: float(v) for k, v in out.items() if math.isfinite(v)}

    def as_dict(self) -> dict[str, Any]:
        """JSON for ``study.json`` and the Optuna storage (infinite values as ``null``)."""
        finite = lambda v: v if math.isfinite(v) else None  # noqa: E731
        return {"what": self.what, "quantity": self.quantity, "statistic": self.statistic, "title": self.title,
                "key": self.key, "lower_is_better": self.lower_is_better, "verdict": self.verdict,
                "sentence": self.sentence,
                "best": self.best, "lines": self.lines(), "head": self.head, "rows": self.rows(),
                "entries": [{"name": e.name, "place": e.place, "tied": e.tied, "centre": finite(e.centre),
                             "low": finite(e.low), "high": finite(e.high), "values": [finite(v) for v in e.values]}
                            for e in self.entries],
                "apart": [{"name": n, "why": w} for n, w in self.apart]}


def metric_name(name: str) -> str:
    """``name`` as a part of an MLflow metric key: lower-case letters, digits and ``_`` (``1.5 (trial 0)``:
    ``1_5_trial_0``)."""
    return re.sub(r"[^a-z0-9_]+", "_", name.lower()).strip("_") or "_"


def _overlaps(a: Entry, b: Entry) -> bool:
    return a.low <= b.high and b.low <= a.high


def _same(a: float, b: float) -> bool:
    return a == b or math.isclose(a, b, rel_tol=REL_TOL, abs_tol=1e-12)


def rank(values: Mapping[str, Sequence[float]], *, what: str, quantity: str, statistic: str = "median",
         lower_is_better: bool = True, apart: Mapping[str, str] | None = None,
         fmt: Callable[[float], str] | None = None, key: str | None = None) -> Ranking:
    """Rank ``values`` (name -> one value a seed; ``inf`` where a seed never got there).

    Args:
        values: per thing varied, its seeds' values (things without a value are left out).
        what: what is ranked, for reading (``variant``).
        quantity: the ranked quantity, for reading (``frames to solve``).
        statistic: ``median`` or ``mean``.
        lower_is_better: the direction.
        apart: things that could not be scored and why (listed apart).
        fmt: how a value reads (default: three decimals).
        key: its part of the metric keys (default: ``quantity``, made a key).

    Raises:
        ValueError: an unknown statistic, or a NaN value.
    """
    if statistic not in STATISTICS:
        raise ValueError(f"statistic: expected one of {sorted(STATISTICS)}, got {statistic!r}")
    fmt = fmt or number()
    sign = 1.0 if lower_is_better else -1.0
    entries = []
    for name, vals in values.items():
        vals = tuple(float(v) for v in vals)
        if any(math.isnan(v) for v in vals):
            raise ValueError(f"{what} {name}: expected numbers (inf for never), got NaN in {list(vals)}")
        if vals:
            entries.append(Entry(name, vals, STATISTICS[statistic](vals), min(vals), max(vals)))
    entries.sort(key=lambda e: sign * float(f"{e.centre:.9g}"))  # tied values keep the order given
    placed: list[Entry] = []
    for i, e in enumerate(entries):
        tied = any(_same(e.centre, o.centre) for o in entries if o is not e)
        place = placed[-1].place if placed and _same(placed[-1].centre, e.centre) else i + 1
        placed.append(Entry(e.name, e.values, e.centre, e.low, e.high, place, tied))
    verdict, sentence = _verdict(placed, what, quantity, statistic, fmt)
    return Ranking(what, quantity, statistic, lower_is_better, tuple(placed), tuple((apart or {}).items()),
                   verdict, sentence, key or metric_name(quantity), fmt)


def _verdict(entries: list[Entry], what: str, quantity: str, statistic: str,
             fmt: Callable[[float], str]) -> tuple[str, str]:
    if not entries:
        return "none", f"No {what} has a {quantity} yet."
    best = entries[0]
    if math.isinf(best.centre):
        return "no clear winner", (f"No clear winner: no {what} has a finite {statistic} {quantity} "
                                   f"({fmt(best.centre)}).")
    if len(entries) == 1:
        return "no clear winner", f"No clear winner: only {what} {best.name} has a {quantity} so far."
    tied = [e.name for e in entries if e.place == 1]
    if len(tied) > 1:
        return "tie", f"A tie: {', '.join(tied)} share the best {statistic} {quantity}, {fmt(best.centre)}."
    lead = f"{what} {best.name} has the best {statistic} {quantity} ({fmt(best.centre)})"
    close = [e.name for e in entries[1:] if _overlaps(e, best)]
    if close:
        return "no clear winner", (f"No clear winner: {lead}, but its range over the seeds ({fmt(best.low)} to "
                                   f"{fmt(best.high)}) overlaps {'that' if len(close) == 1 else 'those'} of "
                                   f"{', '.join(close)}.")
    single = [e.name for e in entries if len(e.values) < 2]
    if single:
        return "no clear winner", (f"No clear winner: {lead}, but {', '.join(single)} "
                                   f"{'rests' if len(single) == 1 else 'rest'} on a single seed, which shows no "
                                   "spread to judge the gap by.")
    return "best", (f"Best: {lead}; its range over the seeds ({fmt(best.low)} to {fmt(best.high)}) is clear of "
                    "every other.")
