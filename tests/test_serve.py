"""``physval serve``: the read-only leaderboard's JSON API, its figures and diagnoses, the page
in a real headless Chromium behind a real uvicorn server (skipped, with the reason, without
Chromium), and the read-only store underneath."""

from __future__ import annotations

import io
import json
import os
import socket
import subprocess
import sys
import time
import urllib.request
from html.parser import HTMLParser
from pathlib import Path

import pytest
import sqlalchemy as sa
from matplotlib import image as mpimg

from physval_data.diagnosis.stored import diagnose_store
from physval_data.ingest import ingest_campaign
from physval_data.scoring import score_protocol
from physval_data.simulate import simulate_campaigns
from physval_data.store import Store

pytest.importorskip("starlette", reason="the [shared] extra (Starlette, uvicorn) is not installed")
from starlette.testclient import TestClient  # noqa: E402

from physval_data.server import create_app  # noqa: E402

REPO = Path(__file__).parents[1]
CAMPAIGNS = (REPO / "tests" / "data" / "pet_clamp_a",
             REPO / "experiments" / "cantilever" / "synthetic-pet-acetate-vps")
CHROMIUM_CANDIDATES = ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome")
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--window-size=1400,2000",
                  "--virtual-time-budget=15000")


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> Store:
    """Two campaigns (one synthetic) × two kirchhoff-rod variants, graded and diagnosed."""
    store = Store(tmp_path_factory.mktemp("serve") / "store")
    for folder in CAMPAIGNS:
        ingest_campaign(folder, store)
    for n in (10, 20):
        simulate_campaigns(store, "cantilever", "kirchhoff-rod", {"n_elements": n})
    score_protocol(store, "cantilever")
    diagnose_store(store)
    return store


@pytest.fixture(scope="module")
def client(store) -> TestClient:
    return TestClient(create_app(Store(store.path, readonly=True)))


def test_api_lists_every_grade_with_its_figure_and_diagnosis(store, client):
    grades = client.get("/api/grades").json()
    scores = store.entries(kind="score")
    assert sorted(r["score_id"] for r in grades) == [e.id for e in scores]
    for row in grades:
        score = store.get(row["score_id"])
        assert row["grade"] == score.attrs["grade"] and row["solver"] == "kirchhoff-rod"
        assert row["variant"] in ({"n_elements": 10}, {"n_elements": 20})
        assert row["synthetic"] == ("Synthetic" in row["title"])
        assert row["diagnosis"] is not None
    only = client.get("/api/grades", params={"grade": grades[0]["grade"]}).json()
    assert only == [r for r in grades if r["grade"] == grades[0]["grade"]]
    campaigns = client.get("/api/campaigns").json()
    assert [c["synthetic"] for c in campaigns] == [False, True]
    assert all(c["submitter"] for c in campaigns)


def test_figures_and_diagnoses_open(store, client):
    row = client.get("/api/grades").json()[0]
    response = client.get(row["figure"])
    assert response.status_code == 200 and response.headers["content-type"] == "image/png"
    pixels = mpimg.imread(io.BytesIO(response.content), format="png")
    assert pixels.shape[1] > 300 and float(pixels[..., :3].var()) > 1e-3
    page = client.get(row["diagnosis"])
    assert page.status_code == 200 and "effect" in page.text
    stored = client.get(row["diagnosis"] + ".json").json()
    assert stored["error"] or stored["result"]["effect"] in page.text


@pytest.mark.parametrize("path", ["/figure/1e3.png", "/figure/../../etc/passwd.png",
                                  "/diagnosis/%27%3B%20DROP%20TABLE%20datasets",
                                  "/diagnosis/99999", "/figure/99999.png"])
def test_hostile_or_unknown_ids_are_refused_as_data(store, client, path):
    before = store.entries()
    response = client.get(path)
    assert response.status_code == 404
    assert store.entries() == before and store.check() == []


def test_the_server_store_is_read_only_in_the_database_itself(store):
    reader = Store(store.path, readonly=True)
    with pytest.raises(sa.exc.OperationalError, match="readonly database"), \
            reader.engine.begin() as con:
        con.execute(sa.text("DELETE FROM datasets"))
    assert len(store.entries()) == len(reader.entries()) > 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(store):
    """``physval serve`` as a subprocess (uvicorn) on a free loopback port."""
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "physval_data.cli", "--store",
                             str(store.path), "serve", "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))
    base = f"http://127.0.0.1:{port}"
    for _ in range(600):
        try:
            with urllib.request.urlopen(base + "/api/campaigns", timeout=2):
                break
        except OSError:
            if proc.poll() is not None:
                pytest.fail(f"physval serve exited: {proc.stderr.read()}")
            time.sleep(0.2)
    yield base
    proc.terminate()
    proc.wait(timeout=30)


def _chromium() -> str:
    import shutil

    for candidate in CHROMIUM_CANDIDATES:
        found = shutil.which(candidate)
        if found:
            return found
    pytest.skip(f"headless Chromium not found (looked for {', '.join(CHROMIUM_CANDIDATES)}):"
                " install Debian's 'chromium' package to run the browser test")


class _Dom(HTMLParser):
    """Body attributes, table rows (score ids), the open dialog, its figure and diagnosis."""

    def __init__(self) -> None:
        super().__init__()
        self.body: dict = {}
        self.rows: list[int] = []
        self.dialog: dict | None = None
        self.figure: dict | None = None
        self.frame: dict | None = None
        self.notices: list[str] = []
        self._notice = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "body":
            self.body = a
        elif tag == "tr" and "data-score-id" in a:
            self.rows.append(int(a["data-score-id"]))
        elif tag == "dialog":
            self.dialog = a
        elif tag == "img" and a.get("id") == "cell-figure":
            self.figure = a
        elif tag == "iframe":
            self.frame = a
        self._notice = tag == "div" and "notice" in (a.get("class") or "")

    def handle_data(self, data):
        if self._notice:
            self.notices.append(data)
            self._notice = False


def _page(base: str, query: str, tmp_path: Path) -> _Dom:
    binary = _chromium()
    result = subprocess.run([binary, *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'p'}",
                             "--dump-dom", f"{base}/{query}"],
                            capture_output=True, timeout=180, check=False)
    assert result.returncode == 0, result.stderr.decode()[-2000:]
    dom = _Dom()
    dom.feed(result.stdout.decode())
    assert dom.body.get("data-state") == "ready", dom.body
    return dom


def test_leaderboard_rows_filters_and_a_figure_in_chromium(store, server, tmp_path):
    grades = json.load(urllib.request.urlopen(server + "/api/grades", timeout=30))
    dom = _page(server, "", tmp_path / "all")
    assert sorted(dom.rows) == sorted(r["score_id"] for r in grades)
    synthetic = next(r for r in grades if r["synthetic"])
    assert [n for n in dom.notices if "SYNTHETIC DATA" in n and synthetic["title"] in n]
    assert dom.dialog is None or "open" not in dom.dialog

    real = [r for r in grades if not r["synthetic"] and r["variant"] == {"n_elements": 20}]
    target = real[0]
    dom = _page(server, f"?synthetic=hide&q=n_elements%3D20&sort=-grade&open={target['score_id']}",
                tmp_path / "filtered")
    assert sorted(dom.rows) == sorted(r["score_id"] for r in real)
    assert dom.body["data-rows"] == str(len(real))
    assert dom.dialog is not None and "open" in dom.dialog
    assert dom.figure["src"] == target["figure"]
    width, height = map(int, dom.figure["data-loaded"].split("x"))  # decoded by Chromium
    assert width > 300 and height > 200
    assert dom.frame is not None and dom.frame["src"] == target["diagnosis"]
