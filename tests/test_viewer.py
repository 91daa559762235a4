"""The plan viewer in a real headless browser (Debian's chromium + chromedriver, selenium): move
the slider, read the drawn bodies and the readouts back from the DOM and compare them with the
solution file at that time; hover, toggles, play/pause, the status line, a screenshot.

Never skipped: without a browser the test fails and says how to install one (.ci/run does)."""

from __future__ import annotations

import json
import re
import shutil
import tempfile
import time

import numpy as np
import pytest
from conftest import DT, Drive, make_plan, state_at, straight_controls

from ompl_mamp.solution import AgentTrajectory, Solution, StepResult, load_solution
from ompl_mamp.viewer import write_page
from statespaces.geometry import rectangle_corners
from statespaces.tractor_trailer import DEFAULT_PARAMS as P, rest_state, simulate

CHROME_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1400,1000",
)
BLUE = (0x1F, 0x77, 0xB4)  # agent colour 0 (matplotlib tab10), as in the PNG pictures


def steering_drive(start, cruise_s: float) -> AgentTrajectory:
    """A drive that swerves while cruising (steering and both joints move): never straight at its end."""
    u = straight_controls(int(round(cruise_s / DT)))
    u[24:28, 0], u[28:36, 0], u[36:40, 0] = 0.1, -0.1, 0.1  # steering from 12 s to 20 s
    xs, cost = simulate(rest_state(*start), u, DT, P, substeps=4)
    return AgentTrajectory(DT * np.arange(len(xs)), xs, u, cost)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """Step 1: a waits 2 s, b drives; step 2: a swerves (so step 2 fails validation: a ends bent)."""
    d = tmp_path_factory.mktemp("viewer")
    scen, step1 = make_plan(
        [Drive("a", (5.0, 10.0, 0.0), 20.0, wait_s=2.0), Drive("b", (5.0, 28.0, 0.0), 10.0)], (80.0, 40.0)
    )
    step2 = StepResult("solved", 1.5, agents={"a": steering_drive((5.0, 10.0, 0.0), 20.0), "b": step1.agents["b"]})
    sol_path = d / "solution.json"
    Solution(scen.to_dict(), P.to_dict(), {"multi": "hand", "single": "made"}, "improved", step1, step2).save(sol_path)
    html = write_page(scen, load_solution(sol_path), d / "plan.html")
    return scen, sol_path, html


@pytest.fixture(scope="module")
def browser():
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if not (chromium and driver):
        pytest.fail(
            "the viewer test needs Debian's chromium and chromium-driver: "
            "apt-get update && apt-get install -y chromium chromium-driver (.ci/run installs them)"
        )
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for flag in CHROME_FLAGS:
        opts.add_argument(flag)
    profile = tempfile.mkdtemp(prefix="ompl-mamp-chromium-")
    opts.add_argument(f"--user-data-dir={profile}")
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(options=opts, service=Service(driver))
    yield drv
    drv.quit()
    shutil.rmtree(profile, ignore_errors=True)


def points(elem) -> np.ndarray:
    return np.array([[float(v) for v in p.split(",")] for p in elem.get_attribute("points").split()])


def displayed(browser, step: str, agent: str) -> tuple[np.ndarray, dict[str, float]]:
    """The drawn body corners (3, 4, 2) and the readout row's values of one vehicle."""
    from selenium.webdriver.common.by import By

    polys = browser.find_elements(By.CSS_SELECTOR, f'g.vehicle[data-step="{step}"][data-agent="{agent}"] polygon.body')
    row = browser.find_element(By.CSS_SELECTOR, f'#readout tr[data-step="{step}"][data-agent="{agent}"]')
    values = {
        td.get_attribute("data-name"): float(td.get_attribute("data-value"))
        for td in row.find_elements(By.CSS_SELECTOR, "td[data-name]")
    }
    return np.stack([points(p) for p in polys]), values


def check_frame(browser, sol: Solution) -> float:
    """Every vehicle on the page equals the solution file at the displayed time; returns that time."""
    from selenium.webdriver.common.by import By

    t = float(browser.find_element(By.ID, "time").get_attribute("data-t"))
    for step_name in ("initial", "improved"):
        for name, traj in getattr(sol, step_name).agents.items():
            want = state_at(traj, t)
            corners, values = displayed(browser, step_name, name)
            np.testing.assert_allclose(corners, rectangle_corners(want, P), rtol=0, atol=2e-4)
            for key, idx in (("x3", 0), ("y3", 1), ("theta3", 2), ("beta3", 3), ("beta2", 4), ("alpha", 5), ("v1", 7)):
                assert values[key] == pytest.approx(want[idx], abs=1e-4), (step_name, name, key, t)
    return t


def test_page_is_self_contained(page):
    _, _, html = page
    text = html.read_text()
    assert not re.search(r"<script[^>]+src=|<link\b|@import|url\(|fetch\(|XMLHttpRequest", text)
    assert set(re.findall(r"https?://[^\s\"'`<>]+", text)) <= {"http://www.w3.org/2000/svg"}


def test_slider_bodies_and_readouts_follow_the_solution(page, browser, tmp_path):
    from PIL import Image
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    scen, sol_path, html = page
    sol = load_solution(sol_path)
    browser.get(html.as_uri())
    assert browser.execute_script("return performance.getEntriesByType('resource').length") == 0  # nothing fetched
    assert check_frame(browser, sol) == 0.0
    slider = browser.find_element(By.ID, "slider")
    ActionChains(browser).move_to_element_with_offset(slider, slider.size["width"] // 5, 0).click().perform()
    t1 = check_frame(browser, sol)
    assert t1 > 5.0  # about 70 % of the way through the plan
    slider.send_keys(Keys.ARROW_RIGHT)
    t2 = check_frame(browser, sol)
    assert t2 > t1
    # step 2's a is steering there: hovering its truck tells speed, steering and joint angles
    truck = browser.find_element(
        By.CSS_SELECTOR, 'g.vehicle[data-step="improved"][data-agent="a"] polygon[data-body="truck"]'
    )
    ActionChains(browser).move_to_element(truck).perform()
    tip = browser.find_element(By.ID, "tooltip")
    assert tip.is_displayed() and tip.get_attribute("data-agent") == "a"
    shown = {k: float(v) for k, v in re.findall(r"(v1|alpha|beta2|beta3)[^=]*= (-?[0-9.]+)", tip.text)}
    want = state_at(sol.improved.agents["a"], t2)
    assert abs(want[5]) > 0.05 and abs(want[4]) > 0.05  # steered, bent
    assert shown["v1"] == pytest.approx(want[7], abs=6e-4)  # 3 decimals, m/s
    for key, idx in (("alpha", 5), ("beta2", 4), ("beta3", 3)):
        assert shown[key] == pytest.approx(np.degrees(want[idx]), abs=6e-3), key  # 2 decimals, degrees
    shot = tmp_path / "viewer.png"
    assert browser.save_screenshot(str(shot))
    pixels = np.asarray(Image.open(shot).convert("RGB")).reshape(-1, 3)
    assert (np.abs(pixels.astype(int) - BLUE).sum(axis=1) < 10).sum() > 200  # agent a's bodies are drawn
    severe = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert not severe, severe


def test_toggles_play_and_status(page, browser):
    from selenium.webdriver.common.by import By

    _, sol_path, html = page
    browser.get(html.as_uri())

    def shown(step, agent):
        g = browser.find_element(By.CSS_SELECTOR, f'g.vehicle[data-step="{step}"][data-agent="{agent}"]')
        row = browser.find_element(By.CSS_SELECTOR, f'#readout tr[data-step="{step}"][data-agent="{agent}"]')
        assert g.is_displayed() == row.is_displayed()
        return g.is_displayed()

    assert shown("initial", "a") and shown("improved", "a")
    browser.find_element(By.ID, "toggle-step-initial").click()
    assert not shown("initial", "a") and not shown("initial", "b") and shown("improved", "b")
    browser.find_element(By.ID, "toggle-agent-b").click()
    assert not shown("improved", "b") and shown("improved", "a")
    browser.find_element(By.ID, "toggle-step-initial").click()
    assert shown("initial", "a") and not shown("initial", "b")
    # play at 20x for a moment, then pause: time moved on, and stays
    browser.find_element(By.CSS_SELECTOR, "#speed option[value='20']").click()
    play = browser.find_element(By.ID, "play")
    play.click()
    time.sleep(0.6)
    play.click()
    t_paused = float(browser.find_element(By.ID, "time").get_attribute("data-t"))
    assert t_paused > 2.0 and play.text == "Play"
    time.sleep(0.3)
    assert float(browser.find_element(By.ID, "time").get_attribute("data-t")) == t_paused
    # status: cost and validation of each step (step 2's a ends bent, away from its goal)
    data = json.loads(browser.execute_script("return JSON.stringify(window.planViewer.data.steps)"))
    s1 = browser.find_element(By.CSS_SELECTOR, '#status .step-status[data-step="initial"]')
    s2 = browser.find_element(By.CSS_SELECTOR, '#status .step-status[data-step="improved"]')
    assert s1.get_attribute("data-valid") == "true" and "valid" in s1.text
    assert f"cost {data['initial']['cost']:.2f}" in s1.text
    assert s2.get_attribute("data-valid") == "false" and "INVALID" in s2.text
    assert any(v.startswith("goal: agent a") for v in data["improved"]["validation"]["violations"])
