"""The MLflow UI in a real browser: ``python -m pipeline.ui``'s links over a user's tiny studies.

Debian's Chromium driven by Playwright's Python package (``executable_path``: no browser
download). ``.ci/system-packages.sh`` installs Chromium; without it these tests skip.
Screenshots are saved under the test's temporary folder (``screens/``).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import optuna
import pytest
from mlflow.tracking import MlflowClient

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = next((p for p in (shutil.which("chromium"), "/usr/bin/chromium") if p and Path(p).is_file()), None)
#: The first load of a page compiles MLflow's scripts: slow on a loaded 2-core machine.
LOAD_MS = 120_000


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def printed_links(log: Path, proc: subprocess.Popen) -> dict[str, str]:
    """``what -> address`` from the lines ``pipeline.ui`` prints before it starts the server."""
    deadline = time.time() + 120
    while time.time() < deadline:
        lines = log.read_text().splitlines() if log.exists() else []
        links = dict(line.strip().rsplit("  ", 1) for line in lines if "  http://" in line)
        if links and any("compare" in k for k in links):
            [header] = [line for line in lines if line.startswith("MLflow UI for ")]
            return {"the UI's address": header.split(" at ", 1)[1].split(" ", 1)[0],
                    **{k.strip(): v.strip() for k, v in links.items()}}
        if proc.poll() is not None:
            break
        time.sleep(0.5)
    pytest.fail(f"pipeline.ui printed no links: {log.read_text()[-2000:] if log.exists() else ''}")


@pytest.fixture(scope="session")
def chromium() -> str:
    """Chromium's path, checked before the (minutes-long) store is built; skips without it."""
    if CHROMIUM is None:
        pytest.skip("Chromium is not installed: .ci/system-packages.sh installs it (Debian package chromium)")
    pytest.importorskip("playwright.sync_api", reason="pip install -e '.[test]' installs playwright")
    return CHROMIUM


@pytest.fixture(scope="module")
def ui(chromium, user_store, tmp_path_factory):
    """``python -m pipeline.ui`` on the user's store: its printed links, and its server answering."""
    port, log = _free_port(), tmp_path_factory.mktemp("ui") / "ui.log"
    with log.open("w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "pipeline.ui", f"tracking.uri={user_store.uri}",
                                 f"port={port}"], cwd=user_store.folder, stdout=out, stderr=subprocess.STDOUT,
                                env={**os.environ, "PYTHONPATH": str(ROOT)}, start_new_session=True)
    try:
        links = printed_links(log, proc)
        deadline = time.time() + 300  # a loaded 2-core machine takes minutes; an idle one seconds
        while True:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=2)
                break
            except OSError:
                if proc.poll() is not None or time.time() > deadline:
                    pytest.fail(f"mlflow server did not start: {log.read_text()[-2000:]}")
                time.sleep(0.5)
        yield links
    finally:
        os.killpg(proc.pid, signal.SIGTERM)  # the server's own process group (start_new_session)
        proc.wait(timeout=30)


@pytest.fixture(scope="module")
def page(chromium, ui):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        tab = browser.new_page(viewport={"width": 1600, "height": 1200})
        tab.set_default_timeout(LOAD_MS)
        yield tab
        browser.close()


@pytest.fixture
def screens(tmp_path) -> Path:
    folder = tmp_path / "screens"
    folder.mkdir()
    return folder


def link(ui: dict[str, str], ending: str) -> str:
    [url] = [v for k, v in ui.items() if k.endswith(ending)]
    return url


def test_ui__the_printed_link_opens_the_studys_training_runs_with_the_columns_that_answer(ui, page, screens):
    page.goto(link(ui, "cleaning-robot-ablation: training runs, best first"))
    for name in ("ablation-no_es-s0", "ablation-original-s1"):
        page.get_by_text(name, exact=True).first.wait_for()
    page.get_by_text("4 matching runs").wait_for()
    page.screenshot(path=str(screens / "study_runs_table.png"))
    assert page.get_by_text("Send your first trace").count() == 0  # not the GenAI view
    assert page.get_by_text("Sort: study/objective").count() == 1
    head = page.locator("[role=columnheader]").all_inner_texts()
    assert {"study/objective", "summary/solved", "zeroshot/coverage", "Duration"} <= {h.strip() for h in head}, head
    assert not {"Dataset", "Source", "Models"} & {h.strip() for h in head}, head
    page.goto(link(ui, "cleaning-robot: runs table"))
    page.get_by_text("ppo-all-empty5x5-s0", exact=True).first.wait_for()
    page.screenshot(path=str(screens / "main_runs_table.png"))
    assert page.get_by_text("Send your first trace").count() == 0
    page.goto(link(ui, "the UI's address"))  # the address it prints first: the experiments, not GenAI's welcome
    page.get_by_text("cleaning-robot-evaluate", exact=True).first.wait_for()
    assert page.get_by_text("Send your first trace").count() == 0
    assert page.get_by_text("Default", exact=True).count() == 0  # no empty Default experiment
    page.get_by_text("Which planner cleans room X best", exact=False).first.wait_for()  # descriptions


def description_table(page, first_cell: str) -> list[list[str]]:
    """The cells of the description's table whose first header cell is ``first_cell``, below the head."""
    table = page.locator("table", has=page.locator("th", has_text=first_cell)).first
    table.wait_for()
    rows = [[c.strip() for c in r.split("\t")] for r in table.locator("tr").all_inner_texts()]
    return rows[1:]


@pytest.mark.parametrize("study, head", [("ablation", "variant"), ("shaping", "R")])
def test_ui__a_study_parent_shows_the_answer_with_its_spread_as_printed_and_as_optuna_keeps_it(
        ui, page, screens, user_store, study, head):
    stored = optuna.load_study(study_name=study, storage=f"sqlite:///{user_store.folder}/optuna.db")
    answer, ranking = stored.user_attrs["answer"], stored.user_attrs["rankings"][0]
    printed = user_store.outputs["study" if study == "ablation" else "shaping"]
    # The printed summary says the same: the verdict and a line a variant (the Optuna attribute "ranking").
    assert answer in printed and all(f"  {line}\n" in printed for line in stored.user_attrs["ranking"])
    page.goto(link(ui, f"study-{study}: results table"))  # the link pipeline.ui prints: no click to the verdict
    page.get_by_text(f"study={study}: ").first.wait_for()
    page.get_by_text(answer, exact=True).first.wait_for()
    assert answer.startswith(("No clear winner", "A tie")), answer  # one or two tiny seeds: never a winner
    more = page.get_by_text("Show more", exact=True)
    if more.count():
        more.first.click()  # one click to the table
    rows = description_table(page, "rank")
    assert rows[:len(ranking["rows"])] == ranking["rows"]  # rank, what varies, statistic, range, seeds, per seed
    assert all(r[3] and r[4] == "2" for r in rows[:len(ranking["rows"])])  # the range over the two seeds
    page.get_by_text(f"Optuna's best trial (one trial, not the answer above").first.wait_for()
    page.screenshot(path=str(screens / f"{study}_parent.png"), full_page=True)


def test_ui__the_study_parents_page_shows_the_trials_and_what_could_not_be_ranked(ui, page, screens):
    page.goto(link(ui, "study-ablation: results table"))
    page.get_by_text("study=ablation: 4 trials (4 complete, 0 running, 0 failed").wait_for()
    more = page.get_by_text("Show more", exact=True)
    if more.count():
        more.first.click()
    table = page.locator("table", has_text="zero-shot coverage (kitchen12x8)")
    table.wait_for()
    rows = {r.inner_text().split("\t")[0].strip(): r.inner_text() for r in table.locator("tr").all()}
    assert "not run" in rows["ablation-original-s0"] and "COMPLETE" in rows["ablation-no_es-s0"]
    page.get_by_text("Not ranked: original (not run: the original input is sized by empty5x5").wait_for()
    table.scroll_into_view_if_needed()
    page.screenshot(path=str(screens / "study_parent.png"))


def test_ui__the_compare_link_shows_the_studys_training_runs_with_the_key_metrics(ui, page, screens):
    page.goto(link(ui, "study-ablation: compare its training runs"))
    page.get_by_text("Comparing 4 Runs from 1 Experiment").wait_for()
    for name in ("ablation-no_es-s0", "ablation-original-s1"):
        page.get_by_text(name, exact=True).first.wait_for()
    for metric in ("study/objective", "study/frames_share", "summary/solved", "summary/frames"):
        page.get_by_text(metric, exact=True).first.wait_for()
    assert page.get_by_text("system/cpu_utilization_percentage", exact=True).count() == 0  # no NaN system rows
    page.get_by_text("Metrics", exact=True).first.scroll_into_view_if_needed()
    page.wait_for_timeout(1000)  # its two scrolled columns settle
    page.screenshot(path=str(screens / "compare.png"))


def test_ui__a_path_picture_renders(ui, page, screens, user_store):
    client = MlflowClient(tracking_uri=user_store.uri)
    exp = client.get_experiment_by_name("cleaning-robot-ablation")
    [parent] = client.search_runs([exp.experiment_id], "tags.study_role = 'parent'")
    page.goto(link(ui, "study-ablation: results table").replace(
        f"/runs/{parent.info.run_id}?", f"/runs/{parent.info.run_id}/artifacts/figures/fig11_paths.png?"))
    page.get_by_text("figures/fig11_paths.png").first.wait_for()
    image = page.locator("img[src^='blob:'], img[src*='get-artifact']").first
    image.wait_for()
    page.wait_for_function("img => img.complete && img.naturalWidth > 100", arg=image.element_handle())
    page.screenshot(path=str(screens / "path_picture.png"))


def test_ui__prints_a_training_view_link_per_experiment_and_study_and_refuses_bad_keys(tmp_path):
    from components.tracking.links import compare_url
    from components.tracking.study_runs import COMPARE_TAG, StudyRuns

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    runs = StudyRuns(uri, "cleaning-robot-shaping")
    parent = runs.start_parent("shaping", {})
    runs.set_tags(parent, {COMPARE_TAG: compare_url(["a"], [runs.experiment_id])})
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-m", "pipeline.ui", f"tracking.uri={uri}", "port=5999", "serve=false"],
                         capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = [ln.strip() for ln in out.stdout.splitlines() if "  http://" in ln]
    assert len(lines) == 3 and all("workflowType=machine_learning" in ln for ln in lines)
    assert lines[0].startswith("cleaning-robot-shaping: training runs, best first")
    assert f"#/experiments/{runs.experiment_id}/runs?viewStateShareKey=cleaning-robot-study&" in lines[0]
    assert lines[1].endswith(f"http://127.0.0.1:5999/#/experiments/{runs.experiment_id}/runs/{parent}"
                             "?workflowType=machine_learning")
    assert lines[2].startswith("study-shaping: compare its training runs") and "#/compare-runs?runs=" in lines[2]
    bad = subprocess.run([sys.executable, "-m", "pipeline.ui", "ports=1"], capture_output=True, text=True,
                         timeout=120, env=env, cwd=tmp_path)
    assert bad.returncode == 2
    assert bad.stderr.strip() == ("error: pipeline.ui: expected key=value with a key of ['host', 'port', 'serve', "
                                  "'tracking.uri'], got 'ports=1'")
