"""``DirtDistance``: how many moves the nearest dirty tile is from the robot and its neighbours."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torchrl.data import Bounded, Composite

from components.transforms.ops import coverage_numba
from components.transforms.ops.common import GridPositionObservation, block_corner_cutting_of, flat_cpu, reads_known


class DirtDistance(GridPositionObservation):
    """The path distance to the nearest dirty tile, read at the robot's 3 x 3 window.

    A crop of the geodesic distance field "moves to the nearest dirty tile" (8-connected
    BFS under the env's move rule), the map-size-free form of DNUT: it says which moves
    bring dirt closer, also around furniture and through doors, where an offset does not.

    Adds (observation, at reset and every step):
        ``"dirt_distance"`` float32 ``[N, 9]``. Columns 0..7, one per move in action order:
        the neighbour's distance minus the robot's (-1 closer, 0 as far, +1 farther; +2
        when the move is blocked). Column 8: the robot's own distance ``d`` squashed to
        ``d / (d + scale)``. All zeros once no dirty tile is left.
        On the known map of a range sensor the distances run over known free tiles to the
        nearest known dirty tile, or, where none is reachable, to the nearest frontier
        target (an unknown tile one move past them; an unknown neighbour is then at 0).
        While known dirt is the goal, a move into an unknown tile reads +2, as blocked.
        All zeros once the robot knows it is done.
    Reads:
        ``"grid"`` (``"known"`` when the env has a range sensor) and ``"position"`` of
        ``CleaningEnv``.

    Speed: one early-exit BFS from the robot and one from each free neighbour (stopping
    two levels past the robot's distance), so a step costs about the area within the
    nearest dirt's distance, not the map's.

    Args:
        scale: ``c`` of ``d / (d + c)``, > 0.
        block_corner_cutting: the diagonal rule; None reads the parent env's.
        in_keys: the grid and position keys (None: the map key follows the env,
            ``StateObservation``).
        out_keys: the one output key.
    """

    def __init__(self, scale: float = 4.0, *, block_corner_cutting: bool | None = None,
                 in_keys: Sequence[str] | None = None, out_keys: Sequence[str] | None = None) -> None:
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not scale > 0:
            raise ValueError(f"scale: expected a number > 0, got {scale!r}")
        super().__init__(in_keys, out_keys, "dirt_distance")
        self.scale = float(scale)
        self._block_given = block_corner_cutting

    @property
    def policy_keys(self) -> list[str]:
        """The keys a policy reads (what ``make_transforms`` concatenates)."""
        return list(self.out_keys)

    def compute(self, grid: torch.Tensor, pos: torch.Tensor) -> torch.Tensor:
        """``[..., 9]`` encoded distances of grids ``[..., H, W]`` at positions ``[..., 2]``."""
        lead, device, g, p = flat_cpu(grid, pos)
        raw = torch.empty((g.shape[0], 9), dtype=torch.int32)
        block = block_corner_cutting_of(self, self._block_given)
        coverage_numba.dirt_distance_kernel(g.numpy(), p.numpy(), block, reads_known(self), raw.numpy())
        centre = raw[:, 8:].float()
        rel = torch.where(raw[:, :8] < 0, torch.full_like(centre, 2.0), raw[:, :8].float() - centre)
        squashed = centre / (centre + self.scale)
        out = torch.cat((rel, squashed), dim=-1)
        out = torch.where(centre < 0, torch.zeros_like(out), out)
        return out.reshape(*lead, 9).to(device)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.out_keys[0]] = Bounded(-1.0, 2.0, shape=(*observation_spec.shape, 9),
                                                     dtype=torch.float32, device=observation_spec.device)
        return observation_spec
