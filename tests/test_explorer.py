"""The explorer page in headless Chromium, used as a person would: controls, buttons, the numbers shown.

Reference numbers come from quadgen.load() (the compiled extension, checked against the
derivation elsewhere); the ghost's from A and B of the same extension, integrated here with RK4.
"""

import io
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import quadgen

ROOT = Path(__file__).resolve().parents[1]
FOLDER = ROOT / "generated" / "explorer"
PAGE = FOLDER / "index.html"
APPLICATION = ROOT / "templates" / "explorer" / "static" / "explorer.js"
CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]
NODE = shutil.which("node")
needs_node = pytest.mark.skipif(NODE is None, reason="needs Node.js (`node`) to check the explorer's scripts")


def close(actual, expected, tolerance=1e-12):
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    error = np.abs(actual - expected)
    assert np.all(error <= tolerance * (1 + np.abs(expected))), f"max difference {error.max():.3g}"
    return error.max()


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        pytest.skip("browser tests need Debian's chromium at /usr/bin/chromium (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="needs the playwright package (the test extra)")
    with sync_api.sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        yield chromium
        chromium.close()


def open_page(browser, url):
    page = browser.new_page(viewport={"width": 1300, "height": 1000})
    page.errors = []
    page.on("pageerror", lambda error: page.errors.append(str(error)))
    page.on("console", lambda message: page.errors.append(message.text) if message.type == "error" else None)
    page.goto(url)
    page.wait_for_function("window.explorer !== undefined")
    return page


def checked_page(browser, query=""):
    page = open_page(browser, PAGE.as_uri() + query)
    yield page
    assert page.errors == []
    page.close()


@pytest.fixture
def page(browser):
    yield from checked_page(browser)


@pytest.fixture(params=["", "?view=2d"], ids=["default-view", "2d-view"])
def any_view(browser, request):
    """The page with the view it picks (WebGL where the browser has it) and with the 2D fallback."""
    yield from checked_page(browser, request.param)


@pytest.fixture
def model():
    return quadgen.load()


def shown(page, selector):
    return float(page.text_content(selector))


@needs_node
def test_the_application_is_an_ordinary_script_copied_as_it_is():
    text = APPLICATION.read_text(encoding="utf-8")
    assert "{{" not in text and "{%" not in text and "{#" not in text  # no template syntax
    assert (FOLDER / "explorer.js").read_bytes() == APPLICATION.read_bytes()
    for script in (APPLICATION, FOLDER / "explorer-config.js", FOLDER / "plus.js"):
        done = subprocess.run([NODE, "--check", str(script)], capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, f"{script.name}: {done.stderr}"


@needs_node
def test_the_config_names_the_model_and_carries_the_presets_as_params_reads_them():
    read = "require(process.argv[1]); process.stdout.write(JSON.stringify(globalThis.explorerConfig));"
    done = subprocess.run([NODE, "-e", read, str(FOLDER / "explorer-config.js")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    config = json.loads(done.stdout)
    assert config["model"] == "quadrotor" and list(config["presets"]) == list(quadgen.Params.presets())
    for name, preset in config["presets"].items():
        params = quadgen.Params.preset(name)
        assert preset == {"p": params.array.tolist(), "sigma": [params.sigma_min, params.sigma_max], "source": params.source}


def test_rotor_controls_and_step_button_fly_the_extensions_rk4(any_view, model):
    page = any_view
    sigma = [1530.5, 1498.25, 1507.0, 1525.75]
    page.check("input[name=mode][value=sigma]")
    for i, value in enumerate(sigma, 1):
        page.fill(f"#command-{i}", repr(value))
        page.press(f"#command-{i}", "Tab")
    page.fill("#dt", "0.005")
    page.press("#dt", "Tab")
    for _ in range(30):
        page.click("#step")
    state = page.evaluate("explorer.state()")

    p = quadgen.Params.preset("crazyflie")
    u = model.inputs_from_rotor_speeds(sigma, p)
    x = np.zeros(12)
    for _ in range(30):
        x = model.step(x, u, 0.005, p)
    assert state["steps"] == 30 and state["dt"] == 0.005 and state["sigma"] == sigma
    close(state["u"], u)
    difference = close(state["x"], x)
    print(f"browser vs quadgen.load().step, 30 steps: max difference {difference:.3g}")
    assert np.abs(x[6:9]).max() > 1e-3  # the command did turn the vehicle
    for i, name in enumerate(model.state_names):
        assert shown(page, f"#x-{name}") == pytest.approx(state["x"][i], rel=6e-6, abs=1e-300)
        assert float(page.get_attribute(f"#x-{name}", "title")) == state["x"][i]
    for i, name in enumerate(model.input_names):
        assert shown(page, f"#u-{name}") == pytest.approx(u[i], rel=6e-6)
    assert "after 30 steps of dt = 0.005 s" in page.text_content("#status")


def test_the_ghost_is_the_model_linearized_about_hover_at_the_start(page, model):
    p = quadgen.Params.preset("hummingbird")
    x0 = np.r_[0.3, -0.2, -1.0, 0.1, 0.0, -0.05, 0.4, 0.05, -0.03, 0.2, -0.1, 0.3]
    u = model.hover_input(p) + [0.002, -0.001, 0.0005, 0.3]
    page.evaluate("explorer.setParams('hummingbird')")
    page.evaluate("(x0) => explorer.reset(x0)", x0.tolist())
    page.evaluate("(u) => explorer.setInputs(u)", u.tolist())
    state = page.evaluate("explorer.step(80)")

    x_star = np.zeros(12)
    x_star[[0, 1, 2, 6]] = x0[[0, 1, 2, 6]]
    u_star = model.hover_input(p)
    A, B = model.A(x_star, u_star, p), model.B(x_star, u_star, p)
    linear = lambda dx: A @ dx + B @ (u - u_star)  # noqa: E731
    dx, dt = x0 - x_star, 0.01
    for _ in range(80):
        k1 = linear(dx)
        k2 = linear(dx + 0.5 * dt * k1)
        k3 = linear(dx + 0.5 * dt * k2)
        k4 = linear(dx + dt * k3)
        dx = dx + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    assert state["linearization"]["x"] == x_star.tolist()
    close(state["linearization"]["u"], u_star)
    difference = close(state["ghost"], x_star + dx)
    print(f"ghost vs RK4 of A, B from quadgen.load(), 80 steps: max difference {difference:.3g}")
    close(state["x"], model.rollout(x0, np.tile(u, (80, 1)), dt, p)[-1])
    for i, name in enumerate(model.state_names):
        assert shown(page, f"#ghost-{name}") == pytest.approx(state["ghost"][i], rel=6e-6, abs=1e-300)


def test_linearization_fails_at_large_angles(page, model):
    """The notes' warning (1.5): near hover the ghost flies with the vehicle; tumbling, it does not."""
    page.evaluate("explorer.setRotorSpeeds([1520, 1516, 1512, 1516])")
    gentle = page.evaluate("explorer.step(20)")
    assert np.abs(np.subtract(gentle["x"], gentle["ghost"])).max() < 1e-3 * np.abs(gentle["x"]).max()
    page.evaluate("explorer.reset()")
    page.evaluate("explorer.setRotorSpeeds([1516, 1546, 1516, 1486])")  # rotor 2 faster, 4 slower: a roll
    tumbling = page.evaluate("explorer.step(100)")
    assert abs(tumbling["x"][8]) > np.pi  # rolled over
    assert tumbling["x"][2] > 1.0 and abs(tumbling["ghost"][2]) < 0.01  # it fell a metre; the linear model did not


def test_an_infeasible_input_is_flagged_as_the_runtime_refuses_it(page, model):
    p = quadgen.Params.preset("crazyflie")
    u = [0.01, 0.0, 0.0, 0.26]
    with pytest.raises(quadgen.InfeasibleRotorCommand) as refused:
        model.rotor_speeds_from_inputs(u, p)
    page.check("input[name=mode][value=u]")
    for i, value in enumerate(u, 1):
        page.fill(f"#command-{i}", repr(value))
        page.press(f"#command-{i}", "Tab")
    state = page.evaluate("explorer.state()")
    rotors = [int(r) for r in re.findall(r"rotor (\d) needs", str(refused.value))]
    assert state["mode"] == "u" and state["u"] == u
    assert state["infeasible"] == rotors == [2]
    flag = page.locator("#feasibility")
    assert "bad" in flag.get_attribute("class") and "rotor 2 would need σ²" in flag.text_content()
    assert page.text_content("#sigma-sigma2") == "infeasible"
    close(state["sigmaSquared"], model.rotor_speed_squares_from_inputs(u, p))

    page.click("#hover")  # the hover command is feasible
    state = page.evaluate("explorer.state()")
    assert state["infeasible"] == [] and "infeasible" not in page.text_content("#feasibility")
    close(state["sigma"], model.rotor_speeds_from_inputs(model.hover_input(p), p))


def test_play_and_pause_step_in_real_time_and_stop(page, model):
    page.click("#play")
    page.wait_for_timeout(400)
    page.click("#play")
    paused = page.evaluate("explorer.state()")
    page.wait_for_timeout(200)
    assert page.evaluate("explorer.state().steps") == paused["steps"] > 0 and not paused["playing"]
    assert page.text_content("#play") == "Play"
    p = quadgen.Params.preset("crazyflie")
    hover = model.hover_input(p)
    sigma = model.rotor_speeds_from_inputs(hover, p)
    expected = model.rollout(np.zeros(12), np.tile(model.inputs_from_rotor_speeds(sigma, p), (paused["steps"], 1)), 0.01, p)
    close(paused["x"], expected[-1])
    page.click("#reset")
    assert page.evaluate("explorer.state()")["steps"] == 0


def test_preset_selector_and_scripted_parameters(page, model):
    page.select_option("#preset", "hummingbird")
    state = page.evaluate("explorer.state()")
    hummingbird = quadgen.Params.preset("hummingbird")
    assert page.evaluate("explorer.params()") == hummingbird.array.tolist() and state["preset"] == "hummingbird"
    close(state["sigma"], model.rotor_speeds_from_inputs(model.hover_input(hummingbird), hummingbird))
    custom = hummingbird.array * [1.5, 1, 1, 1, 1, 1, 1, 1]
    assert page.evaluate("(p) => explorer.setParams(p).params", custom.tolist()) == custom.tolist()
    assert page.input_value("#preset") == "custom"
    error = page.evaluate("() => { try { explorer.setParams({m: -1}); } catch (e) { return e.message; } }")
    assert error == "setParams: p: m must be > 0 (kg), got -1"
    assert page.evaluate("explorer.dt(0.002)") == 0.002 and page.evaluate("explorer.dt()") == 0.002
    assert "setRotorSpeeds: expected 4 finite numbers" in page.evaluate(
        "() => { try { explorer.setRotorSpeeds([1, 2, 3]); } catch (e) { return e.message; } }")


def test_gimbal_lock_stops_the_page_where_the_runtime_stops(page, model):
    x0 = np.zeros(12)
    x0[7], x0[10] = 1.5, 20.0  # pitching up through θ2 = 90°
    page.evaluate("(x0) => explorer.reset(x0)", x0.tolist())
    state = page.evaluate("explorer.step(50)")
    p = quadgen.Params.preset("crazyflie")
    u = np.array(state["u"])
    with pytest.raises(quadgen.SingularStateError) as stopped:
        model.rollout(x0, np.tile(u, (50, 1)), 0.01, p)
    # The page keeps the last state before the one the runtime stops at.
    assert state["steps"] == stopped.value.step - 1
    close(state["x"], stopped.value.states[state["steps"]])
    assert "gimbal lock" in state["singular"] and page.is_disabled("#step")


def test_the_view_is_drawn_and_says_which_it_is(any_view):
    page = any_view
    from PIL import Image

    page.evaluate("explorer.setRotorSpeeds([1600, 1500, 1450, 1530])")
    page.evaluate("explorer.step(10)")
    view = page.evaluate("explorer.redraw().view")
    picture = Image.open(io.BytesIO(page.locator("#view").screenshot())).convert("RGB")
    pixels = np.asarray(picture).reshape(-1, 3)
    colours = len(np.unique(pixels, axis=0))
    assert colours > 50 and pixels.std(axis=0).max() > 10, f"{view} view looks blank: {colours} colours"
    message = page.locator("#view-message")
    if view == "2d":
        assert message.is_visible() and ("no WebGL" in message.text_content() or "?view=2d" in page.url)
    else:
        assert view == "webgl" and not message.is_visible()


def test_the_page_works_served_by_quadgen_explore(browser, model):
    server = subprocess.Popen([sys.executable, "-m", "quadgen.cli", "explore", "--port", "0", "--no-browser"],
                              cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        line = server.stdout.readline()
        url = re.search(r"http://127\.0\.0\.1:\d+/index\.html", line).group(0)
        page = open_page(browser, url)
        page.click("#step")
        state = page.evaluate("explorer.state()")
        p = quadgen.Params.preset("crazyflie")
        u = model.inputs_from_rotor_speeds(model.rotor_speeds_from_inputs(model.hover_input(p), p), p)
        close(state["x"], model.step(np.zeros(12), u, 0.01, p))
        assert page.errors == []
        page.close()
    finally:
        server.terminate()
        server.wait(timeout=10)
