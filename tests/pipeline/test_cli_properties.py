"""Property: whatever map text and overrides a user gives, ``task=evaluate`` ends with exit 0
(and a results.json), or exit 2 with one error line; never a traceback."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cli_inprocess import error_lines, run_cli

ROW_CHARS = "#....R>^<vx "
VALUES = {
    "seed": ["0", "7", "-1", "abc", "1.5", "null", str(2**70)],
    "env.start": ["fixed", "random", "[0,0]", "[1,2]", "[99,0]", "[1]", "[a,b]", "sideways"],
    "env.max_steps": ["1", "40", "0", "-2", "x"],
    "env.block_corner_cutting": ["true", "false", "maybe", "no", "off"],
    "planners.boustrophedon.crosswise": ["true", "no"],
    "env.rewards.clean": ["-1.0", "0", "x"],
    "eval.episodes": ["1", "2", "0", "x"],
    "eval.max_steps": ["null", "3", "0"],
    "eval.planners": ["[zigzag]", "[greedy]", "[random,zigzag]", "[nope]", "[]", "zigzag", "[zigzag,zigzag]"],
    "device": ["cpu", "cuda", "gpu"],
    "variant": ["all", "no_dnut", "nope"],
    # Stores that cannot be used are refused before the evaluation runs (one line, exit 2).
    "tracking.uri": ["sqlite:///mlflow.db", "bogus://x", "sqlite:///room.txt", "http://127.0.0.1:9",
                     "sqlite:///:memory:"],
}

rows = st.lists(st.text(alphabet=ROW_CHARS, min_size=1, max_size=7), min_size=0, max_size=6)
map_texts = st.builds(lambda bom, comment, body: ("\ufeff" if bom else "") + ("; a room\n" if comment else "")
                      + "\n".join(body) + "\n", st.booleans(), st.booleans(), rows)
overrides = st.dictionaries(st.sampled_from(sorted(VALUES)), st.none(), max_size=4).flatmap(
    lambda keys: st.tuples(*(st.sampled_from(VALUES[k]).map(lambda v, k=k: f"{k}={v}") for k in keys)))


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=map_texts, extra=overrides)
def test_cli__any_map_text_and_overrides_end_in_exit_0_or_one_line(text, extra):
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        (tmp / "room.txt").write_text(text, encoding="utf-8")
        args = ["task=evaluate", f"env.map={tmp / 'room.txt'}", "eval.pictures=false",
                f"hydra.run.dir={tmp / 'out'}", *extra]
        code, err = run_cli(args, tmp)
        assert "Traceback" not in err, err[-3000:]
        if code == 0:
            doc = json.loads((tmp / "out" / "results.json").read_text())
            assert doc["planners"] and all(0 <= p["coverage"] <= 1 for p in doc["planners"])
        else:
            assert code == 2 and len(error_lines(err)) == 1, (code, err[-3000:])
