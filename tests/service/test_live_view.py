"""The live view: the feed (SSE of a session's answers, the owner's key, read-only), the
page, and the page drawing a session driven by the SDK in a real headless Chromium."""

from __future__ import annotations

import asyncio
import contextlib
import importlib.util
import json
import math
import os
import shutil
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient

from citf_client import CitfClient
from citf_core.model import ExportedModel
from service.api.convert import snapshot_request
from service.api.live import HEARTBEAT_S, MAX_WATCHERS
from service.api.schemas import PredictRequest
from service.live import LiveFeed, heading_rad, live_message
from service.session import SnapshotRequest
from tests.requires import require
from tests.service.conftest import make_client, stream_bodies
from tests.service.serve import running_server
from tests.service.test_auth import KEY_A, KEY_B, bearer, entries

ROOT = Path(__file__).resolve().parents[2]
# docs' screenshot is rewritten only when asked (make screenshots), so a test run leaves
# the checkout clean; otherwise the screenshot goes to the test's temporary folder.
DOCS_SCREENSHOT = ROOT / "docs" / "figures" / "live-view.png"


def scene(t_s: float) -> list[dict[str, Any]]:
    """Six vehicles on three 3.7 m lanes, vehicle 3 changing lanes to the left, and vehicle
    7 seen from t = 3.0 s only (so it is kinematic while the others have the model's 3 s)."""
    cars = [(1, 0.0, 0.0, 24.0), (2, 18.0, 0.0, 23.0), (3, 6.0, 3.7, 21.0),
            (4, 30.0, 3.7, 22.0), (5, 12.0, 7.4, 25.0), (6, 40.0, 7.4, 24.0)]  # fmt: skip
    out = []
    for vid, x0, y0, v in cars:
        vy = 0.9 if vid == 3 and t_s > 2.0 else 0.0
        y = y0 + vy * (t_s - 2.0)
        out.append({"id": vid, "x": x0 + v * t_s, "y": y, "vx": v, "vy": vy,
                    "length": 4.6, "width": 1.9})  # fmt: skip
    if t_s >= 3.0:
        out.append({"id": 7, "x": 60.0 + 20.0 * t_s, "y": 0.0, "vx": 20.0, "vy": 0.0})
    return out


def request(t_s: float, **extra: Any) -> SnapshotRequest:
    body = {"timestamp": t_s, "vehicles": scene(t_s), **extra}
    return snapshot_request(PredictRequest.model_validate(body))


# --- the feed's mailbox, without a server ---


def test_a_watcher_gets_the_latest_answer_only_and_of_its_own_session() -> None:
    async def run() -> None:
        feed = LiveFeed()
        answer = {"objects": [], "pending": []}
        with feed.watch("a", "s") as watch, feed.watch("b", "s") as other:
            assert feed.watchers("a", "s") == 1
            feed.publish("a", "s", request(1.0), answer)
            feed.publish("a", "s", request(2.0), answer)  # the slow watcher skips 1.0
            assert json.loads(await watch.take(1.0) or b"")["stamp"] == 2.0
            assert await watch.take(0.01) is None
            assert await other.take(0.01) is None  # another tenant's session of that id
        assert feed.watchers("a", "s") == 0

    asyncio.run(run())


def test_an_unwatched_session_builds_no_message(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(*args: object) -> bytes:
        raise AssertionError("built a message nobody watches")

    monkeypatch.setattr("service.live.live_message", fail)
    LiveFeed().publish("a", "s", request(1.0), {"objects": []})


def test_a_message_that_cannot_be_built_does_not_fail_the_answer(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def fail(*args: object) -> bytes:
        raise ValueError("broken")

    monkeypatch.setattr("service.live.live_message", fail)
    feed = LiveFeed()
    with feed.watch("a", "s"):
        feed.publish("a", "s", request(1.0), {"objects": []})


def test_headings_come_from_the_sent_heading_else_a_velocity() -> None:
    vehicles = PredictRequest.model_validate({"timestamp": 1.0, "vehicles": [
        {"id": 1, "x": 0.0, "y": 0.0, "heading": 0.3, "vx": 0.0, "vy": 5.0},
        {"id": 2, "x": 9.0, "y": 0.0, "vx": 0.0, "vy": 5.0},
        {"id": 3, "x": 19.0, "y": 0.0, "vx": 0.1, "vy": 0.1},
        {"id": 4, "x": 29.0, "y": 0.0},
    ]}).vehicles  # fmt: skip
    assert [heading_rad(v.current()) for v in vehicles] == [0.3, math.pi / 2, None, None]


def test_the_message_is_the_snapshot_and_the_compact_answer(model: ExportedModel) -> None:
    import numpy as np

    table = np.zeros((2, 6))
    table[:, 0] = [0.2, 0.4]
    obj = {"object_id": 1, "predicted_paths": [{"confidence": 1.0, "path": table}]}
    message = json.loads(live_message(request(3.0), {"objects": [obj], "pending": [7]}))
    assert [v["id"] for v in message["vehicles"]] == [1, 2, 3, 4, 5, 6, 7]
    assert message["vehicles"][0]["length"] == 4.6
    path = message["answer"]["objects"][0]["predicted_paths"][0]["path"]
    assert [p["t"] for p in path] == [0.2, 0.4] and set(path[0]) >= {"sigma_x", "rho"}
    assert message["answer"]["pending"] == [7]


# --- the routes, on an app with keys ---


@pytest.fixture
def keyed(model_dir: Path, model: ExportedModel) -> Iterator[TestClient]:
    with make_client(model_dir, model, api_keys=entries()) as c:
        yield c


def test_the_page_needs_no_key_and_loads_nothing_from_elsewhere(keyed: TestClient) -> None:
    r = keyed.get("/v1/sessions/any-session/view")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert "<canvas" in r.text and "http://" not in r.text and "https://" not in r.text
    assert "connect-src 'self'" in r.headers["content-security-policy"]
    bad = keyed.get("/v1/sessions/a%20b/view")
    assert bad.status_code == 422 and bad.json()["error"]["field"] == "session_id"


def test_the_feed_is_the_owners_only(keyed: TestClient) -> None:
    for body in stream_bodies("mine", seconds=0.2):
        assert keyed.post("/v1/predict", json=body, headers=bearer(KEY_A)).status_code == 200
    r = keyed.get("/v1/sessions/mine/live")
    assert r.status_code == 401 and r.json()["error"]["field"] == "authorization"
    for key, sid in ((KEY_B, "mine"), (KEY_A, "unknown")):
        r = keyed.get(f"/v1/sessions/{sid}/live", headers=bearer(key))
        assert r.status_code == 404 and r.json()["error"]["field"] == "session_id"
    r = keyed.get("/v1/sessions/mine/live", headers={**bearer(KEY_A), "X-Session-Id": "x"})
    assert r.status_code == 400


# --- a real server of the shipped model ---


@pytest.fixture(scope="module")
def server_url() -> Iterator[str]:
    env = {"CITF_API_KEYS": entries(), "CITF_WARMUP": "false", "CITF_KEY_RATE_PER_S": "1000"}
    with running_server(ROOT / "models" / "citf-default", **env) as port:
        yield f"http://127.0.0.1:{port}"


class FeedReader:
    """The events of ``GET /v1/sessions/{id}/live`` read in a thread: (name, data) pairs."""

    def __init__(self, url: str, session_id: str, key: str) -> None:
        self.events: list[tuple[str, Any]] = []
        self.status: int | None = None
        self._thread = threading.Thread(target=self._read, args=(url, session_id, key))
        self._thread.start()

    def _read(self, url: str, session_id: str, key: str) -> None:
        with httpx.stream(
            "GET", f"{url}/v1/sessions/{session_id}/live", headers=bearer(key), timeout=30
        ) as r:
            self.status = r.status_code
            name = ""
            for line in r.iter_lines():
                if line.startswith("event: "):
                    name = line[7:]
                elif line.startswith("data: "):
                    self.events.append((name, json.loads(line[6:])))
                    if name == "end":
                        return

    def wait_for(self, name: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not any(n == name for n, _ in self.events):
            assert time.monotonic() < deadline, f"no {name!r} event: {self.events[-3:]}"
            time.sleep(0.02)

    def join(self) -> None:
        self._thread.join(timeout=HEARTBEAT_S + 10)


def test_the_feed_pushes_each_answer_and_never_changes_the_session(server_url: str) -> None:
    with CitfClient(server_url, api_key=KEY_A) as client:
        session = client.session("watched")
        session.send(0.0, scene(0.0))
        other = httpx.get(f"{server_url}/v1/sessions/watched/live", headers=bearer(KEY_B))
        assert other.status_code == 404
        feed = FeedReader(server_url, "watched", KEY_A)
        feed.wait_for("watching", 10)
        stamps = [k / 10 for k in range(1, 35)]
        for t in stamps:
            session.send(t, scene(t))
        deadline = time.monotonic() + 10
        while not feed.events or feed.events[-1][1].get("stamp") != stamps[-1]:
            assert time.monotonic() < deadline, feed.events[-1:]
            time.sleep(0.02)
        info = client.session_info("watched")
        assert info is not None and info.snapshots == 1 + len(stamps)  # watching added none
        answers = [d for n, d in feed.events if n == "answer"]
        got = [a["stamp"] for a in answers]
        assert got == sorted(got) and set(got) <= set(stamps)  # in order, newest kept
        last = answers[-1]["answer"]
        assert {o["source"] for o in last["objects"]} == {"model", "kinematic"}
        assert client.http.delete("/v1/sessions/watched").status_code == 204
        feed.wait_for("end", HEARTBEAT_S + 5)
        feed.join()
    assert feed.status == 200


def test_an_autoware_session_is_watched_in_the_compact_form(server_url: str) -> None:
    from tests.service.test_autoware import body, scene

    with httpx.Client(base_url=server_url, headers=bearer(KEY_A)) as http:
        first = http.post("/v1/predict/autoware", json=body(0.0, scene(0.0), session_id="aw"))
        assert first.status_code == 200
        feed = FeedReader(server_url, "aw", KEY_A)
        feed.wait_for("watching", 10)
        for k in range(1, 6):
            r = http.post("/v1/predict/autoware", json=body(k / 10, scene(k / 10), session_id="aw"))
            assert r.status_code == 200
        deadline = time.monotonic() + 10
        while not feed.events or feed.events[-1][1].get("stamp") != 0.5:
            assert time.monotonic() < deadline, feed.events[-1:]
            time.sleep(0.02)
        message = feed.events[-1][1]
        assert [v["heading"] for v in message["vehicles"]] == pytest.approx([0.0, math.pi / 2])
        assert [v["length"] for v in message["vehicles"]] == [4.4, 4.4]
        paths = [p for o in message["answer"]["objects"] for p in o["predicted_paths"]]
        assert paths and all(set(p["path"][0]) == {"t", "x", "y", "sigma_x", "sigma_y", "rho"}
                             for p in paths)  # fmt: skip
        assert http.delete("/v1/sessions/aw").status_code == 204
        feed.wait_for("end", HEARTBEAT_S + 5)
        feed.join()


def _first_event(lines: Iterator[str]) -> str:
    name = ""
    for line in lines:
        if line.startswith("event: "):
            name = line[7:]
        elif not line and name:
            return name
    raise AssertionError("the feed ended without an event")


def test_a_session_has_at_most_eight_feeds_and_a_closed_one_stops_watching(
    server_url: str,
) -> None:
    url = f"{server_url}/v1/sessions/crowd/live"
    with httpx.Client(headers=bearer(KEY_A), timeout=30) as http, contextlib.ExitStack() as open_:
        assert http.post(f"{server_url}/v1/predict", json=stream_bodies("crowd")[0]).is_success
        readers = []  # a line iterator that is dropped closes its connection
        for _ in range(MAX_WATCHERS):
            r = open_.enter_context(http.stream("GET", url))
            readers.append(r.iter_lines())
            assert r.status_code == 200 and _first_event(readers[-1]) == "watching"
        refused = http.get(url, timeout=5)  # a feed let in would time out
        assert refused.status_code == 429 and refused.json()["error"]["field"] == "session_id"
        open_.close()  # the views go away
        deadline = time.monotonic() + 5
        while True:
            with http.stream("GET", url) as r:
                if r.status_code == 200:
                    break
            assert time.monotonic() < deadline, "closed feeds still count as watchers"
            time.sleep(0.1)
        assert http.delete(f"{server_url}/v1/sessions/crowd").status_code == 204


def _browser() -> Any:
    """A headless Chromium driven by selenium (skipped where one is missing, failed under
    CI, which installs them)."""
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    need = "chromium and chromium-driver (apt-get install chromium chromium-driver)"
    require(chromium is not None and driver is not None, need)
    require(importlib.util.find_spec("selenium") is not None, "selenium (the dev extra)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                "--window-size=1200,640", "--hide-scrollbars"):  # fmt: skip
        options.add_argument(arg)
    return webdriver.Chrome(options=options, service=Service(executable_path=driver))


def _wait(browser: Any, condition: str, timeout_s: float = 20) -> Any:
    """The value of the JS expression ``condition`` once it is truthy."""
    deadline = time.monotonic() + timeout_s
    while not (value := browser.execute_script(f"return {condition}")):
        status = browser.execute_script("return document.getElementById('status').textContent")
        assert time.monotonic() < deadline, f"{condition} never held; status: {status}"
        time.sleep(0.05)
    return value


def _click(browser: Any, vehicle_id: int) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    x, y = browser.execute_script(f"return citfView.screenOf({vehicle_id})")
    canvas = browser.find_element("id", "scene")
    size = canvas.size  # move_to_element_with_offset counts from the element's centre
    offset = (round(x - size["width"] / 2), round(y - size["height"] / 2))
    ActionChains(browser).move_to_element_with_offset(canvas, *offset).click().perform()


# pixels of the page's colours of model and kinematic paths (#1b9e4b, #e67e22)
_COLOUR_PIXELS = """
const c = document.getElementById('scene'), d = c.getContext('2d')
  .getImageData(0, 0, c.width, c.height).data;
let model = 0, kinematic = 0;
for (let i = 0; i < d.length; i += 4) {
  if (Math.abs(d[i] - 27) + Math.abs(d[i + 1] - 158) + Math.abs(d[i + 2] - 75) < 30) model++;
  if (Math.abs(d[i] - 230) + Math.abs(d[i + 1] - 126) + Math.abs(d[i + 2] - 34) < 30) kinematic++;
}
return [model, kinematic];
"""


def test_the_view_draws_a_live_session_in_a_headless_browser(
    server_url: str, tmp_path: Path
) -> None:
    shot = DOCS_SCREENSHOT if os.environ.get("CITF_WRITE_SCREENSHOTS") else tmp_path / "view.png"
    browser = _browser()
    try:
        with CitfClient(server_url, api_key=KEY_A) as client:
            session = client.session("drive-1")
            session.send(0.0, scene(0.0))
            browser.get(f"{server_url}/v1/sessions/drive-1/view")
            _wait(browser, "document.getElementById('status').dataset.state === 'key'")
            browser.find_element("id", "key").send_keys(KEY_A)
            browser.find_element("css selector", "#keyform button").click()
            _wait(browser, "document.getElementById('status').dataset.state === 'watching'")
            for k in range(1, 35):
                session.send(k / 10, scene(k / 10))
            _wait(browser, "document.getElementById('status').dataset.stamp === '3.4'")
        data = browser.find_element("id", "status").get_property("dataset")
        assert (data["vehicles"], data["model"], data["kinematic"]) == ("7", "6", "1")
        model_px, kinematic_px = browser.execute_script(_COLOUR_PIXELS)
        assert model_px > 500 and kinematic_px > 50, (model_px, kinematic_px)
        _click(browser, 7)
        _wait(browser, "document.getElementById('panel').dataset.vehicle === '7'")
        assert "unknown" in browser.find_element("id", "panel").text
        _click(browser, 3)
        _wait(browser, "document.getElementById('panel').dataset.vehicle === '3'")
        panel = browser.find_element("id", "panel").text
        assert "source: model" in panel and "lateral" in panel and "brake" in panel
        shot.parent.mkdir(parents=True, exist_ok=True)
        assert browser.save_screenshot(str(shot))
        assert shot.stat().st_size > 10_000
    finally:
        browser.quit()


def test_the_view_waits_for_a_session_that_starts_after_it(server_url: str) -> None:
    browser = _browser()
    try:
        browser.get(f"{server_url}/v1/sessions/later/view")
        _wait(browser, "document.getElementById('status').dataset.state === 'key'")
        browser.find_element("id", "key").send_keys(KEY_A)
        browser.find_element("css selector", "#keyform button").click()
        _wait(browser, "document.getElementById('status').dataset.state === 'waiting'")
        with CitfClient(server_url, api_key=KEY_A) as client:
            session = client.session("later")
            for k in range(100):  # real time at 10 Hz, until the page's retry finds it
                session.send(k / 10, scene(k / 10))
                if (
                    browser.execute_script("return document.getElementById('status').dataset.state")
                    == "live"
                ):
                    break
                time.sleep(0.1)
        data = browser.find_element("id", "status").get_property("dataset")
        assert data["state"] == "live" and int(data["vehicles"]) >= 6
    finally:
        browser.quit()
