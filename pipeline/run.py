"""Command line: ``python -m pipeline.run [task=train|evaluate|plan|watch] [study=<name>] [key=value ...]``.

The path of a run: :func:`cli` refuses a command line Hydra could not use (one line), Hydra
composes the config (``pipeline/conf``), :func:`run_task` turns it into checked settings
(:mod:`pipeline.settings`) and hands them to the task's entry function (``task._target_``:
``pipeline.train.train_task``, ``pipeline.evaluate.evaluate_task``, ...) or to the study
runner (:mod:`pipeline.study`). Each returns a JSON-ready document, so notebooks call the
same functions without this script (:mod:`pipeline.notebook`).
"""

from __future__ import annotations

import logging
import signal
import sys

from collections.abc import Sequence

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.utils import get_method
from mlflow.exceptions import MlflowException
from omegaconf import DictConfig

from components.env.maps.errors import MapError
from components.training.collectors.parallel import CollectorFailed
from components.training.loop import TrainingDiverged
from pipeline.runs import interrupts
from pipeline.runs.ending import reason
from pipeline.runs.outage import bound_http_retries, is_outage, outage_line
from pipeline.settings.command_line import argv_problem, one_line, study_alias
from pipeline.settings.errors import ConfigError
from pipeline.settings.load import Settings, load_settings, prepare

log = logging.getLogger(__name__)
#: Errors that come from what the user asked for: reported in one line, exit status 2.
USER_ERRORS = (ConfigError, MapError, FileNotFoundError)
#: Failures of the machine or the store during the work (a full disk, a store gone away, a
#: diverged training): one line, exit status 1; the run they hit ends FAILED with the reason.
RUN_ERRORS = (OSError, MlflowException, TrainingDiverged, CollectorFailed)


def run_task(cfg: DictConfig | Settings, overrides: Sequence[str] | None = None) -> dict:
    """Check the whole config, then run the study it names (``study=<name>``) or its task.

    ``overrides``: the command line's (see :func:`~pipeline.settings.load.load_settings`).
    """
    settings = prepare(load_settings(cfg, overrides=overrides))
    if settings.study is not None:
        from pipeline.study.task import study_task

        return study_task(settings)
    return get_method(settings.entry)(settings)


@hydra.main(version_base=None, config_path="conf", config_name="config")
def main(cfg: DictConfig) -> None:
    interrupts.install()
    bound_http_retries()
    try:
        run_task(cfg, overrides=list(HydraConfig.get().overrides.task))
    except USER_ERRORS as err:
        print(f"error: {one_line(err, limit=1000)}", file=sys.stderr)
        sys.exit(2)
    except RUN_ERRORS as err:
        line = outage_line(err) if is_outage(err) else reason(err)
        print(f"error: {one_line(line, limit=1000)}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt as err:
        signum = interrupts.signal_of(err)
        name = signal.Signals(signum).name
        print(f"interrupted: stopped by {name}; a training run is marked KILLED (train.resume=true continues it)",
              file=sys.stderr)
        sys.exit(128 + signum)  # as shells report a process a signal ended: 130 for SIGINT, 143 for SIGTERM


def cli() -> None:
    """Entry point: refuse unknown group options and overrides Hydra cannot apply in one line,
    then hand over to Hydra."""
    sys.argv[1:] = study_alias(sys.argv[1:])
    problem = argv_problem(sys.argv[1:])
    if problem is not None:
        print(f"error: {problem}", file=sys.stderr)
        sys.exit(2)
    main()


if __name__ == "__main__":
    cli()
