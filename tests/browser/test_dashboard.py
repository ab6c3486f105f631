"""The dashboard in headless Chromium: start a run and watch it learn, compare runs, deploy a policy."""

from __future__ import annotations

import math
import re

import httpx
from playwright.sync_api import expect

from tests.api.robot_endpoints import exported_policy, robot_process
from tests.browser.conftest import screenshot
from tests.deploy.training import train_tiny_bc_policy
from tests.utils.processes import start_worker, stop_process, wait_for


def test_token_prompt_then_start_probe_run_and_watch_its_curve_grow(page_for, dexlab_env, tmp_path, factory):
    factory("episode", dataset="bottle-demos", label="success", steps=30)
    worker = start_worker(dexlab_env, tmp_path, "browser")
    try:
        page = page_for("write")
        page.goto("/#/new")
        page.select_option("#f-kind", "probe")
        page.fill("#f-seeds", "0, 0")
        page.click("button[type=submit]")
        expect(page.locator("[data-error-for=seeds]")).to_contain_text("seeds must be distinct")
        page.fill("#f-seeds", "1")
        page.fill("#f-budget", "40")
        page.fill("#f-overrides", '{"step_seconds": 0.15}')
        screenshot(page, "new-run")
        page.click("button[type=submit]")
        expect(page).to_have_url(re.compile(r"#/runs/\d+$"))
        root = page.locator("#points").locator("xpath=../..")
        page.wait_for_function("() => +document.querySelector('#view > div').dataset.points > 0", timeout=60_000)
        first = int(root.get_attribute("data-points"))
        page.wait_for_function(f"() => +document.querySelector('#view > div').dataset.points > {first}", timeout=30_000)
        expect(page.locator("#status")).to_have_text("succeeded", timeout=60_000)
        page.wait_for_function("() => +document.querySelector('#view > div').dataset.points == 40", timeout=15_000)
        expect(page.locator(".chart-title").first).to_have_text("probe/step")
        screenshot(page, "run")
    finally:
        stop_process(worker)


CURVES = {
    "charts/episodic_return": lambda i, s, seed: 800 * s * (1 - math.exp(-i / 80)) + 40 * math.sin(i / 3 + seed),
    "charts/success_rate": lambda i, s, seed: s * min(1, i / 200),
    "losses/qf1_loss": lambda i, s, seed: 50 * math.exp(-i / 60) + 2,
}


def _seed_runs(factory) -> list[int]:
    from backend.db.engine import session_scope
    from backend.db.models import Metric

    ids = []
    for algorithm, scale in (("cl-sac", 1.0), ("sac", 0.5)):
        for seed in (0, 1):
            run_id = factory("run", algorithm=algorithm, task="bottle", seed=seed, name=f"{algorithm}-bottle-s{seed}",
                             progress=1.0, current_step=3000, total_steps=3000)
            with session_scope() as session:
                session.add_all(Metric(run_id=run_id, key=key, step=i * 10, wall_time=100.0 + i,
                                       value=f(i, scale, seed))
                                for i in range(300) for key, f in CURVES.items())
            for step, rate in ((1000, 0.3 * scale), (3000, 0.9 * scale - 0.05 * seed)):
                factory("evaluation", run_id=run_id, step=step, kind="final" if step == 3000 else "periodic",
                        success_rate=rate, success_ci_low=max(0, rate - 0.2), success_ci_high=min(1, rate + 0.15))
            ids.append(run_id)
    return ids


def test_runs_table_compare_and_run_page(page_for, factory):
    ids = _seed_runs(factory)
    page = page_for("read")
    page.goto("/#/runs")
    expect(page.locator("tbody tr")).to_have_count(4)
    page.click("th[data-sort=best_success]")
    expect(page.locator("th.sorted-desc")).to_have_text("Best success")
    expect(page.locator("tbody tr").first.locator("td").nth(2)).to_have_text("cl-sac-bottle-s0")
    page.click("th[data-sort=best_success]")
    expect(page.locator("th.sorted-asc")).to_have_text("Best success")
    expect(page.locator("tbody tr").first.locator("td").nth(2)).to_have_text("sac-bottle-s1")
    page.select_option("select[name=algorithm]", "cl-sac")
    expect(page.locator("tbody tr")).to_have_count(2)
    screenshot(page, "runs")
    page.locator("[data-select]").nth(0).check()
    page.locator("[data-select]").nth(1).check()
    page.select_option("select[name=algorithm]", "")
    expect(page.locator("tbody tr")).to_have_count(4)
    for i in range(4):
        page.locator("[data-select]").nth(i).check()
    page.click("#compare")
    expect(page.locator(".chart-legend span")).to_have_count(4)
    page.check("#group")
    expect(page.locator(".chart-legend span")).to_have_count(2)
    expect(page.locator(".chart-legend")).to_contain_text("cl-sac (n=2)")
    expect(page.locator("#table td.cell-good")).to_contain_text("88%")
    screenshot(page, "compare")
    page.goto(f"/#/runs/{ids[0]}")
    expect(page.locator(".chart-title")).to_have_count(4)
    page.fill("#smooth", "0.9")
    page.select_option("#xaxis", "wall_time")
    screenshot(page, "run-detail")


def _settled(api: httpx.Client, headers: dict[str, str], *, deployments: int, episodes: int) -> dict:
    """Wait for the event the card then shows: the robot has `deployments` records, none pending, and its
    current one counts `episodes` evaluation episodes; returns that current deployment.

    (A push can take seconds on a loaded host; the test waits for it to finish, not for a fixed time.)
    """
    seen: dict[str, dict] = {}

    def done() -> bool:
        robot = api.get("/api/v1/robots", headers=headers).json()["data"][0]
        history = api.get(f"/api/v1/robots/{robot['id']}/deployments", headers=headers).json()["data"]
        seen["current"] = robot["current"]
        return (len(history) == deployments and all(d["status"] != "pending" for d in history)
                and robot["current"] is not None and robot["current"]["episodes"] == episodes)

    wait_for(done, timeout=120, what=f"{deployments} settled deployments, the current one with {episodes} episodes")
    return seen["current"]


SHOWN_MS = 15_000
"""How long the card may take to show a state the API already has (it polls every 2 s)."""


def test_register_robot_deploy_policy_and_see_it_active(page_for, live_server, factory, make_token, dexlab_env,
                                                         tmp_path):
    write = {"Authorization": f"Bearer {make_token('write')}"}
    with httpx.Client(base_url=live_server, timeout=10) as api:
        trained = train_tiny_bc_policy(api, write, dexlab_env, tmp_path)
        weights, config = exported_policy(2)
        other = factory("policy", name="random-mlp", algorithm="bc", weights=weights, config=config)
        with robot_process(dexlab_env, tmp_path) as robot:
            page = page_for("admin")
            page.goto("/#/robots")
            page.fill("input[name=name]", "sim-arm")
            page.fill("input[name=url]", "http://wrong")
            page.click("#register button")
            expect(page.locator("[data-error-for=url]")).not_to_be_empty()
            page.fill("input[name=url]", robot.url)
            page.fill("input[name=token]", make_token("write"))
            page.select_option("select[name=task]", "bottle")
            page.click("#register button")
            card = page.locator("[data-robot]")
            expect(card).to_have_count(1)
            current = card.locator("[data-current]")
            card.locator("[data-policy]").select_option(str(trained["id"]))
            card.locator("[data-episodes]").fill("3")
            card.locator("[data-deploy]").click()
            first = _settled(api, write, deployments=1, episodes=3)
            assert first["policy_id"] == trained["id"] and first["status"] == "active"
            expect(current).to_contain_text("active", timeout=SHOWN_MS)
            expect(current).to_contain_text(f"#{trained['id']}")
            expect(current.locator(".stat", has_text="Eval episodes")).to_contain_text("3")
            expect(current.locator(".stat", has_text="Success rate")).to_contain_text(
                f"{100 * first['success_rate']:.0f}%")
            card.locator("[data-policy]").select_option(str(other))
            card.locator("[data-episodes]").fill("0")
            card.locator("[data-deploy]").click()
            assert _settled(api, write, deployments=2, episodes=0)["policy_id"] == other
            history = card.locator("[data-history] tr")
            expect(history).to_have_count(3)
            expect(history.nth(1)).to_contain_text("active", timeout=SHOWN_MS)
            expect(history.nth(2)).to_contain_text("superseded")
            card.locator("[data-rollback]").click()
            assert _settled(api, write, deployments=3, episodes=0)["policy_id"] == trained["id"]
            expect(card.locator("[data-history]")).to_contain_text("rolled_back", timeout=SHOWN_MS)
            expect(history).to_have_count(4)
            expect(history.nth(1)).to_contain_text("active")
            expect(current).to_contain_text(f"#{trained['id']}")
            card.locator("[data-episodes]").fill("2")
            card.locator("[data-evaluate]").click()
            again = _settled(api, write, deployments=3, episodes=2)
            assert again["policy_id"] == trained["id"]
            expect(current.locator(".stat", has_text="Eval episodes")).to_contain_text("2", timeout=SHOWN_MS)
            expect(current.locator(".stat", has_text="Success rate")).to_contain_text(
                f"{100 * again['success_rate']:.0f}%")
            card.locator("[data-health]").click()
            expect(card.locator("[data-health-out]")).to_contain_text(f'"policy_sha256":"{trained["sha256"]}"')
            screenshot(page, "robots")


def test_datasets_label_and_episode_player(page_for, factory):
    for label in ("success", "unlabelled", "failure"):
        factory("episode", dataset="bottle-demos", label=label, steps=60, operator="ana")
    page = page_for("write")
    page.goto("/#/datasets")
    page.click("tr[data-id]")
    rows = page.locator("#episodes tbody tr")
    expect(rows).to_have_count(3)
    rows.nth(1).locator("button[data-label=discard]").click()
    expect(rows.nth(1)).to_contain_text("discard")
    screenshot(page, "datasets")
    rows.nth(0).locator("a").click()
    expect(page.locator(".chart-title").first).to_contain_text("action")
    page.fill("#scrub", "30")
    expect(page.locator("#at")).to_contain_text("step 30")
    screenshot(page, "episode")
