"""Why the paper's method, read literally, fails on living20: the measurements behind docs/RESULTS.md.

Three subcommands, each printing JSON lines:

- ``traps CKPT ...``: each policy's greedy episode on ``living20``: where it first repeats a
  collision with an unchanged observation (an argmax policy then repeats it for ever), the
  8 tile rewards, heading and DNUT there, and whether DNUT's direction is an obstacle.
- ``patterns``: for each built-in room, the share of free tiles whose 8-neighbour obstacle
  pattern never occurs in the empty 5x5 room, or in the recipe's 256 furnished 5x5 rooms.
- ``returns CKPT ...``: greedy on ``empty5x5`` from all 200 start tiles and headings: the
  mean shaped return (RS, R = 1.5), the paper's return (tile + turn rewards), steps,
  revisits and rotations.

Usage: ``python benchmarks/paper/paper_diagnosis.py traps|patterns|returns [CKPT ...]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import numpy as np  # noqa: E402
import torch  # noqa: E402
from torchrl.envs import TransformedEnv  # noqa: E402

from components.env.constants import DELTAS  # noqa: E402
from components.env.env import CleaningEnv  # noqa: E402
from components.env.maps.generator import RoomGenerator  # noqa: E402
from components.env.maps.rooms import BUILTIN_ROOMS, load_room  # noqa: E402
from components.planners.policy import PolicyPlanner  # noqa: E402
from components.transforms.stacked_shaping import StackedValueShaping  # noqa: E402

#: The recipe's training rooms (pipeline/conf/config.yaml's generator).
RECIPE_ROOMS = RoomGenerator(height=5, width=5, furniture_density=0.15, furniture_size=1)


def trap(checkpoint: str, room: str = "living20", cap: int = 3000) -> dict:
    """The first repeated collision of a greedy episode, with what the policy saw there."""
    policy = PolicyPlanner.from_checkpoint(checkpoint, mode="greedy")
    env = policy.wrap_env(CleaningEnv(load_room(room), 1, max_steps=cap, seed=0))
    td, before = env.reset(), None
    with torch.no_grad():
        for t in range(cap):
            obs = td["observation"][0].clone()
            td = policy(td)
            nxt = env.step(td).pop("next")
            if bool(nxt["done"][0]):
                return {"room": room, "finished_at": t + 1, "cleaned": bool(nxt["terminated"][0])}
            if bool(nxt["collision"][0]) and before is not None and torch.equal(before, nxt["observation"][0]):
                local, dnut, action = obs[:8].tolist(), obs[16:18].tolist(), int(td["action"][0])
                step = tuple(int(np.sign(round(v, 3))) for v in dnut)
                towards = DELTAS.index(step) if step != (0, 0) else None
                return {"room": room, "stuck_at_step": t, "dirty_left": int(nxt["dirty_left"][0]), "local": local,
                        "heading": int(obs[8:16].argmax()), "dnut": [round(v, 3) for v in obs[16:].tolist()],
                        "action": action, "action_into_obstacle": local[action] == -2.0,
                        "dnut_direction_is_obstacle": towards is not None and local[towards] == -2.0}
            before = nxt["observation"][0].clone()
            td = nxt
    return {"room": room, "capped_at": cap}


def neighbour_patterns(obstacles: np.ndarray) -> list[int]:
    """Each free tile's 8 neighbours as a bit mask (bit ``a``: the tile in heading ``a`` is blocked)."""
    h, w = obstacles.shape
    out = []
    for r in range(h):
        for c in range(w):
            if not obstacles[r, c]:
                out.append(sum(1 << a for a, (dr, dc) in enumerate(DELTAS)
                               if not (0 <= r + dr < h and 0 <= c + dc < w) or obstacles[r + dr, c + dc]))
    return out


def patterns() -> list[dict]:
    empty = set(neighbour_patterns(load_room("empty5x5").obstacles))
    bank = {p for i in range(256) for p in neighbour_patterns(RECIPE_ROOMS(i).obstacles)}
    lines = []
    for name in BUILTIN_ROOMS:
        tiles = neighbour_patterns(load_room(name).obstacles)
        lines.append({"room": name, "free_tiles": len(tiles),
                      "unseen_in_empty5x5": round(sum(p not in empty for p in tiles) / len(tiles), 3),
                      "unseen_in_recipe_rooms": round(sum(p not in bank for p in tiles) / len(tiles), 3),
                      "patterns_empty5x5": len(empty), "patterns_recipe_rooms": len(bank)})
    return lines


def returns(checkpoint: str, cap: int = 100) -> dict:
    """Greedy on empty5x5 from every start tile and heading; the means over those 200 episodes."""
    room = load_room("empty5x5")
    maps = [replace(room.with_start((r, c)), heading=h) for r in range(5) for c in range(5) for h in range(8)]
    policy = PolicyPlanner.from_checkpoint(checkpoint, mode="greedy")
    env = policy.wrap_env(TransformedEnv(CleaningEnv(maps, len(maps), max_steps=cap, seed=0), StackedValueShaping(1.5)))
    n = len(maps)
    sums = {k: torch.zeros(n) for k in ("shaped_return", "paper_return", "steps", "revisits", "rotations")}
    alive, cleaned = torch.ones(n, dtype=torch.bool), torch.zeros(n, dtype=torch.bool)
    td = env.reset()
    with torch.no_grad():
        while alive.any():
            nxt = env.step(policy(td)).pop("next")
            a = alive.float()
            turns = nxt["turns"].reshape(-1).float()
            sums["shaped_return"] += a * nxt["reward"].reshape(-1)
            sums["paper_return"] += a * (nxt["tile_reward"].reshape(-1) - 0.5 * turns)
            sums["steps"] += a
            sums["revisits"] += a * (~nxt["new_tile"].reshape(-1) & ~nxt["collision"].reshape(-1)).float()
            sums["rotations"] += a * turns
            cleaned |= alive & nxt["terminated"].reshape(-1)
            alive &= ~nxt["done"].reshape(-1)
            td = nxt
    return {"checkpoint": checkpoint, "starts": n, "cleaned_share": round(cleaned.float().mean().item(), 3),
            **{k: round(v.mean().item(), 2) for k, v in sums.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("what", choices=["traps", "patterns", "returns"])
    parser.add_argument("checkpoints", nargs="*")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.what == "patterns":
        lines = patterns()
    else:
        fn = trap if args.what == "traps" else returns
        lines = [{"checkpoint": c, **fn(c)} for c in args.checkpoints]
    for line in lines:
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
