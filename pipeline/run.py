"""Command line: ``python -m pipeline.run [task=train|evaluate|...] [study=<name>] [key=value ...]``.

The task config's ``_target_`` names the function that runs it; each takes the whole
config and returns a JSON-ready metrics dict, so studies and notebooks can call the same
functions without this script.
"""

from __future__ import annotations

import logging
import sys

import hydra
from hydra.utils import get_method
from mlflow.exceptions import MlflowException
from omegaconf import DictConfig

from components.env.maps.errors import MapError
from components.training.loop import TrainingDiverged
from pipeline import interrupts
from pipeline.cli_checks import check_group_choices, check_overrides, one_line, study_alias
from pipeline.errors import ConfigError
from pipeline.run_checks import check_run_config
from pipeline.run_end import reason
from pipeline.store_checks import check_store
from pipeline.train_checks import writable_folder

log = logging.getLogger(__name__)
#: Errors that come from what the user asked for: reported in one line, exit status 2.
USER_ERRORS = (ConfigError, MapError, FileNotFoundError)
#: Failures of the machine or the store during the work (a full disk, a store gone away, a
#: diverged training): one line, exit status 1; the run they hit ends FAILED with the reason.
RUN_ERRORS = (OSError, MlflowException, TrainingDiverged)
#: Exit status after Ctrl-C / SIGINT (128 + the signal's number, as shells report it).
INTERRUPTED = 130


def run_task(cfg: DictConfig) -> dict:
    """Run the study named by ``cfg.study`` (unless ``none``), else the task named by ``cfg.task``
    (the keys every task shares are checked first)."""
    check_run_config(cfg)
    if cfg.study.name != "none":
        check_store(cfg)
        return get_method("pipeline.study.study_task")(cfg)
    return get_method(cfg.task._target_)(cfg)


@hydra.main(version_base=None, config_path="conf", config_name="config")
def main(cfg: DictConfig) -> None:
    interrupts.install()
    try:
        run_task(cfg)
    except USER_ERRORS as err:
        print(f"error: {one_line(err, limit=1000)}", file=sys.stderr)
        sys.exit(2)
    except RUN_ERRORS as err:
        print(f"error: {one_line(reason(err), limit=1000)}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        print("interrupted: stopped by SIGINT; a training run is marked KILLED (train.resume=true continues it)",
              file=sys.stderr)
        sys.exit(INTERRUPTED)


def output_problem(argv: list[str]) -> str | None:
    """The error line for a ``hydra.run.dir`` that cannot be written (Hydra makes it before any of
    this project's code runs, and reports a failure as a traceback), or None."""
    given = [a.split("=", 1)[1] for a in argv if a.startswith("hydra.run.dir=")]
    if not given or "${" in given[-1]:
        return None
    try:
        writable_folder(given[-1], "hydra.run.dir")
    except ConfigError as err:
        return str(err)
    return None


def cli() -> None:
    """Entry point: refuse unknown group options and overrides Hydra cannot apply in one line,
    then hand over to Hydra."""
    sys.argv[1:] = study_alias(sys.argv[1:])
    argv = sys.argv[1:]
    problem = check_group_choices(argv) or (check_overrides(argv) if "--help" not in argv else None) \
        or output_problem(argv)
    if problem is not None:
        print(f"error: {problem}", file=sys.stderr)
        sys.exit(2)
    main()


if __name__ == "__main__":
    cli()
