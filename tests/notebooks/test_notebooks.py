"""The notebooks run top to bottom in a real Jupyter kernel; none is committed with outputs.

Each notebook has one cell tagged ``parameters``; the tests add a cell after it with tiny
settings (a few thousand frames, small rooms) and a private work folder, so the default run
stays short. The notebooks' own defaults are run by the slow test (each within 2 minutes
on an idle 2-core machine).
"""

from __future__ import annotations

import time
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = ROOT / "notebooks"
TINY_PPO = '["algo.config.frames_per_batch=1024", "env.max_steps=100", "eval.max_steps=200"]'
#: Settings a test run gives each notebook, in the order they run (04 reads 02's tracked run).
TINY = {
    "01_environment.ipynb": 'PLANNER_MAP = "kitchen12x8"\nEPISODE_CAP = 300',
    "02_training.ipynb": f'FRAMES = 2048\nN_ENVS = 32\nEVAL_MAP = "kitchen12x8"\nEVAL_EPISODES = 1\nEXTRA = {TINY_PPO}',
    "03_shaping_study.ipynb": 'N_TRIALS = 2\nFRAMES = 2048\nN_ENVS = 32\nZERO_SHOT_CAP = 100\n'
                              'EXTRA = ["algo.config.frames_per_batch=1024", "env.max_steps=60"]',
    "04_ablation_and_transfer.ipynb": f'VARIANTS = ["original", "all"]\nFRAMES = 2048\nN_ENVS = 32\n'
                                      f'EVAL_MAP = "kitchen12x8"\nZERO_SHOT_CAP = 200\nEXTRA = {TINY_PPO}',
    "05_learned_cleaner.ipynb": 'SUITE = "smoke"\nPATH_ROOM = "kitchen12x8"',
    "06_unknown_rooms.ipynb": 'ROOM = "kitchen12x8"\nSUITE = "smoke"\nSUITE_PLANNERS = ["frontier", "lane_tour"]',
    "07_learned_online_cleaner.ipynb": 'SUITE = "smoke"\nMAX_ROOMS = 2\nPATH_ROOM = "kitchen12x8"',
}


def _read(name: str) -> nbformat.NotebookNode:
    return nbformat.read(NOTEBOOKS / name, as_version=4)


def _parameter_cell(nb: nbformat.NotebookNode) -> int:
    tagged = [i for i, c in enumerate(nb.cells) if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1, f"expected one cell tagged 'parameters', got {len(tagged)}"
    return tagged[0]


def execute(name: str, work: Path, settings: str = "") -> float:
    """Run notebook ``name`` in a fresh kernel with ``settings`` after its parameter cell; seconds taken."""
    nb = _read(name)
    where = f"WORK_DIR = {str(work)!r}\nTRACKING_URI = {f'sqlite:///{work}/mlflow.db'!r}\n"
    nb.cells.insert(_parameter_cell(nb) + 1, nbformat.v4.new_code_cell(where + settings))
    start = time.perf_counter()
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(work)}}).execute()
    return time.perf_counter() - start


def test_notebooks__are_all_tested_and_committed_without_outputs():
    assert sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")) == sorted(TINY)
    for name in TINY:
        nb = _read(name)
        nbformat.validate(nb)
        _parameter_cell(nb)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert cell.outputs == [] and cell.execution_count is None, f"{name}: a cell has outputs"


def test_notebooks__readme_links_every_notebook():
    readme = (ROOT / "README.md").read_text()
    for name in TINY:
        assert f"(notebooks/{name})" in readme, f"README.md does not link notebooks/{name}"


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("notebooks")


@pytest.mark.parametrize("name", list(TINY))
def test_notebook__runs_top_to_bottom(name, work):
    execute(name, work, TINY[name])


@pytest.mark.slow
@pytest.mark.parametrize("name", list(TINY))
def test_notebook__defaults_run_within_two_minutes(name, tmp_path):
    seconds = execute(name, tmp_path)
    assert seconds < 120, f"{name} took {seconds:.0f} s at its default settings"
