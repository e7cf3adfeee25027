"""JupyterLab in headless Chromium, for the explorer tests (``make test-browser``).

The server runs on 127.0.0.1 with a random token, with fresh Jupyter config, data, runtime,
settings and workspace folders and ``MIBE_LAB_FAST=1``, on a copy of ``notebooks/`` in a temporary
folder, so that JupyterLab's autosave can never write into the repository. The browser is the
system's Chromium (Debian's ``chromium``; ``MIBE_LAB_CHROMIUM`` names another binary), driven by
Playwright without ``playwright install``. Screenshots go to ``out/browser/``.

This folder is collected only when a path inside it is named (``pytest tests/browser``): ``pytest
tests`` (``make test``) leaves it out and needs neither JupyterLab nor a browser. When it is named
and JupyterLab, Playwright or Chromium is missing, the run stops at once with what to install.

Helpers reach the tests through fixtures (``--import-mode=importlib``: a test module cannot import
a sibling module).
"""

from __future__ import annotations

import importlib.util
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
NOTEBOOKS = REPO / "notebooks"
SHOWN_DATA = ("data/results", "data/figures")
"""Folders whose files notebooks show by a markdown link (``![...](../data/figures/...)``)."""
SHOTS = REPO / "out" / "browser"

VIEWPORT = {"width": 1536, "height": 864}
"""The most common laptop screen (1920 x 1080 at 125 % scaling), with JupyterLab's file browser
open: notebook outputs get about 1,100 px."""

CHROMIUM_CANDIDATES = (
    "/usr/lib/chromium/chromium",
    "chromium",
    "chromium-browser",
    "google-chrome",
    "google-chrome-stable",
)
"""Where a system Chromium is looked for, first match wins (Debian's real binary first: its
``/usr/bin/chromium`` is a shell wrapper)."""

START_TIMEOUT_S = 120.0
KERNEL_TIMEOUT_S = 180.0


def _requested(config: pytest.Config) -> bool:
    """True when a command-line path lies inside this folder (or is this folder)."""
    base = Path(config.invocation_params.dir)
    for arg in config.args:
        path = (base / arg.split("::")[0]).resolve()
        if path == HERE or HERE in path.parents:
            return True
    return False


def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    """Leave this folder out unless it was named on the command line."""
    if HERE in Path(collection_path).resolve().parents and not _requested(config):
        return True
    return None


def find_chromium() -> str | None:
    """The Chromium binary to drive: ``MIBE_LAB_CHROMIUM``, else the first of ``CHROMIUM_CANDIDATES``.

    Raises:
        FileNotFoundError: if ``MIBE_LAB_CHROMIUM`` is set but names no executable file.
    """
    named = os.environ.get("MIBE_LAB_CHROMIUM", "").strip()
    if named:
        if not (os.path.isfile(named) and os.access(named, os.X_OK)):
            raise FileNotFoundError(f"MIBE_LAB_CHROMIUM={named!r} is not an executable file")
        return named
    for candidate in CHROMIUM_CANDIDATES:
        found = shutil.which(candidate)
        if found:
            return found
    return None


def missing_tools() -> list[str]:
    """What the browser tests need and this machine lacks, each with how to get it."""
    missing = [
        f"the Python package {name!r} (pip install -e '.[browser]', or make test-browser)"
        for name in ("jupyterlab", "playwright")
        if importlib.util.find_spec(name) is None
    ]
    try:
        chromium = find_chromium()
    except FileNotFoundError as error:
        missing.append(str(error))
    else:
        if chromium is None:
            missing.append(
                "a Chromium browser: none of " + ", ".join(CHROMIUM_CANDIDATES) + " exists "
                "(apt-get install chromium, which make test-browser runs as root, or set "
                "MIBE_LAB_CHROMIUM to a Chromium or Chrome binary)"
            )
    return missing


def pytest_collection_modifyitems(
    session: pytest.Session, config: pytest.Config, items: list[pytest.Item]
) -> None:
    """Stop, not skip, when the browser tests were asked for and cannot run here."""
    if not any(HERE in Path(item.path).resolve().parents for item in items):
        return
    missing = missing_tools()
    if missing:
        pytest.exit("the browser tests cannot run; missing:\n  - " + "\n  - ".join(missing), returncode=1)


# --- processes ----------------------------------------------------------------------------------


def _children() -> dict[int, list[int]]:
    """Parent PID -> child PIDs of every process (``ps``, Linux and macOS)."""
    table = subprocess.run(
        ["ps", "-A", "-o", "pid=,ppid="], capture_output=True, text=True, check=True
    ).stdout
    children: dict[int, list[int]] = {}
    for line in table.split("\n"):
        if line.strip():
            pid, ppid = (int(x) for x in line.split())
            children.setdefault(ppid, []).append(pid)
    return children


def descendants(pid: int) -> set[int]:
    """Every live process below ``pid``."""
    children, found, todo = _children(), set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    # a zombie (exited, not yet reaped by its parent) counts as gone
    stat = Path(f"/proc/{pid}/stat")
    return not (stat.exists() and stat.read_text().rsplit(")", 1)[-1].split()[0] == "Z")


@pytest.fixture(scope="session")
def no_process_left():
    """Fails the session's teardown if any process started under these tests outlives it.

    Torn down after the server and the browser (which depend on it): whatever still runs below
    this process then (a kernel, JupyterLab, Chromium, Playwright's driver) is killed by its PID
    and named in the error.
    """
    yield
    deadline = time.monotonic() + 20
    left = descendants(os.getpid())
    while left and time.monotonic() < deadline:
        time.sleep(0.5)
        left = {pid for pid in left if _alive(pid)}
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert not left, f"processes left behind by the browser tests (killed): {sorted(left)}"


# --- JupyterLab ---------------------------------------------------------------------------------


@dataclass
class Lab:
    """A running JupyterLab server: its address, token, process and notebook folder."""

    url: str
    token: str
    process: subprocess.Popen
    root: Path
    log: Path
    home: Path = field(repr=False)

    def api(self, path: str, method: str = "GET") -> object:
        """JSON from the server's REST API (``path`` like ``/api/sessions``)."""
        request = urllib.request.Request(
            f"{self.url}{path}", method=method, headers={"Authorization": f"token {self.token}"}
        )
        with urllib.request.urlopen(request, timeout=30) as response:
            body = response.read()
        return json.loads(body) if body else None

    def shutdown_kernels(self) -> None:
        """Shut down every session's kernel, so that notebooks tested earlier stop using the CPUs."""
        for session in self.api("/api/sessions"):
            self.api(f"/api/sessions/{session['id']}", method="DELETE")
        for kernel in self.api("/api/kernels"):
            self.api(f"/api/kernels/{kernel['id']}", method="DELETE")

    def log_tail(self, chars: int = 3000) -> str:
        """The end of the server's log."""
        return self.log.read_text(errors="replace")[-chars:]


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def start_lab(home: Path) -> Lab:
    """JupyterLab on a copy of ``notebooks/`` under ``home``, with its own Jupyter folders.

    Raises:
        RuntimeError: with the server log, if it exits or does not answer within
            ``START_TIMEOUT_S``.
    """
    site = home / "repository"  # the server's root: notebooks/ and data/ below it, as in the repository
    root = site / "notebooks"
    shutil.copytree(NOTEBOOKS, root, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    # the figures the notebooks show by reference (``../data/...`` in markdown) are served too
    for shown in SHOWN_DATA:
        (site / shown).mkdir(parents=True)
        for image in (REPO / shown).glob("*.*"):
            if image.suffix in (".png", ".gif"):  # copies: the server refuses links out of its root
                shutil.copy2(image, site / shown / image.name)
    folders = {
        name: home / name for name in ("config", "data", "runtime", "settings", "workspaces", "ipython")
    }
    for folder in folders.values():
        folder.mkdir()
    # the news feed would fetch from the internet; nothing else is changed from a fresh install
    (folders["config"] / "labconfig").mkdir()
    (folders["config"] / "labconfig" / "page_config.json").write_text(
        json.dumps({"disabledExtensions": {"@jupyterlab/apputils-extension:announcements": True}})
    )
    env = {
        **os.environ,
        "JUPYTER_CONFIG_DIR": str(folders["config"]),
        "JUPYTER_DATA_DIR": str(folders["data"]),
        "JUPYTER_RUNTIME_DIR": str(folders["runtime"]),
        "JUPYTERLAB_SETTINGS_DIR": str(folders["settings"]),
        "JUPYTERLAB_WORKSPACES_DIR": str(folders["workspaces"]),
        "IPYTHONDIR": str(folders["ipython"]),
        "JUPYTER_PLATFORM_DIRS": "1",
        "MIBE_LAB_FAST": "1",
    }
    env.pop("MPLBACKEND", None)  # as a student's kernel: the notebooks' own %matplotlib inline
    token, port = secrets.token_hex(24), _free_port()
    command = [
        sys.executable,
        "-m",
        "jupyterlab",
        "--no-browser",
        "--ip=127.0.0.1",
        f"--port={port}",
        f"--IdentityProvider.token={token}",
        f"--ServerApp.root_dir={site}",
        "--ServerApp.terminals_enabled=False",
        "--LabApp.extension_manager=readonly",
        "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
        "--LabApp.expose_app_in_browser=True",
    ]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        command.append("--allow-root")
    log = home / "jupyterlab.log"
    with log.open("w") as sink:
        process = subprocess.Popen(
            command, env=env, cwd=root, stdout=sink, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL
        )
    lab = Lab(f"http://127.0.0.1:{port}", token, process, root, log, home)
    deadline = time.monotonic() + START_TIMEOUT_S
    while True:
        try:
            lab.api("/api/status")
            return lab
        except (urllib.error.URLError, ConnectionError):
            if process.poll() is not None or time.monotonic() > deadline:
                stop_lab(lab)
                raise RuntimeError(
                    f"JupyterLab did not start (exit code {process.poll()}):\n{lab.log_tail()}"
                ) from None
            time.sleep(0.5)


def root_relative(lab: Lab, name: str) -> str:
    """``name`` (a file in the notebook folder) as a path under the server's root."""
    return f"{lab.root.name}/{name}"


def stop_lab(lab: Lab) -> None:
    """Shut the server and its kernels down by the server's PID; SIGKILL whatever is left."""
    below = descendants(lab.process.pid)  # the kernels
    if lab.process.poll() is None:
        lab.process.send_signal(signal.SIGTERM)  # jupyter_server shuts its kernels down on SIGTERM
        try:
            lab.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            lab.process.kill()
            lab.process.wait(timeout=10)
    for pid in below:
        if _alive(pid):
            os.kill(pid, signal.SIGKILL)


@pytest.fixture(scope="session")
def lab(tmp_path_factory, no_process_left):
    """The session's JupyterLab server (``Lab``)."""
    server = start_lab(tmp_path_factory.mktemp("jupyterlab"))
    try:
        yield server
    finally:
        stop_lab(server)


# --- the browser --------------------------------------------------------------------------------


@pytest.fixture(scope="session")
def browser(no_process_left):
    """Headless system Chromium under Playwright."""
    from playwright.sync_api import sync_playwright

    driver = sync_playwright().start()
    try:
        chromium = driver.chromium.launch(executable_path=find_chromium(), headless=True)
        try:
            yield chromium
        finally:
            chromium.close()
    finally:
        driver.stop()


@pytest.fixture(scope="session")
def shots() -> Path:
    """``out/browser/``, emptied once per session; the screenshots are CI artefacts."""
    shutil.rmtree(SHOTS, ignore_errors=True)
    SHOTS.mkdir(parents=True)
    return SHOTS


@pytest.fixture
def console() -> list[str]:
    """Console errors and uncaught page errors of the test's page, as text."""
    return []


@pytest.fixture
def page(browser, lab, console):
    """A fresh browser context and page; its console errors go to ``console``.

    Afterwards every kernel is shut down, so each notebook's test starts on idle CPUs.
    """
    context = browser.new_context(viewport=VIEWPORT)
    tab = context.new_page()
    tab.on(
        "console",
        lambda message: (
            console.append(f"console.{message.type}: {message.text}") if message.type == "error" else None
        ),
    )
    tab.on("pageerror", lambda error: console.append(f"page error: {error}"))
    try:
        yield tab
    finally:
        context.close()
        lab.shutdown_kernels()


# --- driving a notebook -------------------------------------------------------------------------

PANEL = "window.jupyterapp.shell.currentWidget"

STATE_JS = f"""() => {{
    const panel = {PANEL};
    const kernel = panel.sessionContext.session && panel.sessionContext.session.kernel;
    const cells = panel.model.cells;
    let running = 0;
    for (let i = 0; i < cells.length; i++) {{
        if (cells.get(i).type === 'code' && cells.get(i).executionState === 'running') running++;
    }}
    return {{kernel: kernel ? kernel.status : null, running}};
}}"""

# every output in the page, the widgets' own output areas included
PROBLEMS_JS = f"""() => {{
    const found = [];
    {PANEL}.content.widgets.forEach((cell, index) => {{
        cell.node.querySelectorAll('.jp-OutputArea-output').forEach(out => {{
            const mime = out.getAttribute('data-mime-type') || '';
            if (mime.includes('stderr') || mime.includes('error')) {{
                const where = out.closest('.widget-output') ? 'a widget output of cell' : 'cell';
                found.push(`${{where}} ${{index}} (${{mime}}): ${{out.textContent.trim().slice(-800)}}`);
            }}
        }});
    }});
    return found;
}}"""

# the width a figure is meant to have: its own, or the one its output asks for (Image(width=...))
SCALED_FIGURES_JS = f"""() => {{
    const found = [];
    {PANEL}.content.widgets.forEach((cell, index) => {{
        cell.node.querySelectorAll('.jp-OutputArea-output img').forEach(img => {{
            const meant = img.hasAttribute('width') ? Number(img.getAttribute('width')) : img.naturalWidth;
            if (meant > img.clientWidth + 1) {{
                found.push(`cell ${{index}}: a figure ${{meant}} px wide is shown ` +
                           `${{img.clientWidth}} px wide`);
            }}
        }});
    }});
    return found;
}}"""

IMAGES_LOADED_JS = f"""() => Array.from({PANEL}.node.querySelectorAll('.jp-OutputArea-output img'))
    .every(img => img.complete && img.naturalWidth > 0)"""

LAYOUT_JS = """(explorer, minTrack) => {
    const found = [];
    explorer.querySelectorAll('.widget-label, .widget-label-basic, .widget-readout').forEach(label => {
        const text = label.textContent.replace('\\u200b', '').trim();
        if (text && label.scrollWidth > label.clientWidth + 1) {
            found.push(`label "${text}" is cut: ${label.clientWidth} of its ${label.scrollWidth} px shown`);
        }
    });
    explorer.querySelectorAll('.widget-slider').forEach(slider => {
        const track = slider.querySelector('.noUi-target');
        const width = track ? track.getBoundingClientRect().width : 0;
        if (width < minTrack) {
            const label = slider.querySelector('.widget-label').textContent;
            found.push(`slider "${label}" has a track ${Math.round(width)} px wide (< ${minTrack} px)`);
        }
    });
    return found;
}"""

# counts the figures an output widget shows after a change, one per distinct image
WATCH_JS = """(out) => {
    if (!out.__redraws) {
        out.__redraws = new Set();
        new MutationObserver(mutations => {
            for (const m of mutations) for (const node of m.addedNodes) {
                if (node.nodeType !== 1) continue;
                const imgs = node.tagName === 'IMG' ? [node] : Array.from(node.querySelectorAll('img'));
                imgs.forEach(img => { if (img.src !== out.__before) out.__redraws.add(img.src); });
            }
        }).observe(out, {childList: true, subtree: true});
    }
    const img = out.querySelector('img');
    out.__before = img ? img.src : null;
    out.__redraws.clear();
    return out.__before;
}"""

REDRAWS_JS = """(out) => {
    const img = out.querySelector('img');
    return {redraws: out.__redraws.size, src: img ? img.src : null, text: out.textContent};
}"""

NO_REDRAW_S = 3.0
"""Seconds of an idle kernel after a change, with no new figure, that count as no redraw."""

MIN_TRACK_PX = 100
"""Narrowest usable slider track (ipywidgets' default is 124 px; notebook 12's was 62 px)."""


@dataclass
class Redraw:
    """What one change of a control did to its explorer's figure."""

    control: str
    how: str
    redraws: int
    changed: bool
    seconds: float
    text: str


class Notebook:
    """One notebook opened in JupyterLab: open, Run All, inspect, move its controls."""

    def __init__(self, page, lab: Lab, name: str):
        self.page, self.lab, self.name = page, lab, name
        self.timings: dict[str, float] = {}

    # -- state
    def state(self) -> dict:
        """``{"kernel": status or None, "running": code cells still queued or running}``."""
        return self.page.evaluate(STATE_JS)

    def wait_idle(self, timeout: float = KERNEL_TIMEOUT_S, steady: float = 1.0) -> None:
        """Until the kernel is idle and no cell is queued, ``steady`` seconds in a row.

        Raises:
            TimeoutError: naming the last state seen.
        """
        deadline, since = time.monotonic() + timeout, None
        while True:
            state = self.state()
            now = time.monotonic()
            if state["kernel"] == "idle" and state["running"] == 0:
                since = since or now
                if now - since >= steady:
                    return
            else:
                since = None
            if now > deadline:
                raise TimeoutError(f"{self.name}: not idle after {timeout:.0f} s (last seen {state})")
            time.sleep(0.25)

    def dirty(self) -> bool:
        """True when the notebook's tab shows it modified (the dot in place of the close button)."""
        return self.page.evaluate("""() => {
            const tab = document.querySelector('#jp-main-dock-panel .lm-TabBar-tab.lm-mod-current');
            return tab.classList.contains('jp-mod-dirty');
        }""")

    def metadata_changes(self) -> dict:
        """Metadata keys whose value in the open notebook differs from the file: ``{key: [file, open]}``."""
        shown = self.page.evaluate(f"() => {PANEL}.context.model.toJSON().metadata")
        stored = json.loads((self.lab.root / self.name).read_text())["metadata"]
        return {
            key: [stored.get(key), shown.get(key)]
            for key in sorted(set(shown) | set(stored))
            if stored.get(key) != shown.get(key)
        }

    def cells(self) -> list[dict]:
        """``[{"type", "source"}]`` of every cell, as JupyterLab holds them."""
        return self.page.evaluate(f"""() => {PANEL}.content.widgets.map(cell =>
            ({{type: cell.model.type, source: cell.model.sharedModel.getSource()}}))""")

    def cell(self, index: int):
        """A Playwright locator of cell ``index``."""
        self.page.evaluate(f"(i) => {PANEL}.content.widgets[i].node.setAttribute('data-test-cell', i)", index)
        return self.page.locator(f"[data-test-cell='{index}']")

    # -- actions
    def open(self) -> None:
        """Open the notebook alone (a reset workspace) and wait for its kernel to be idle."""
        start = time.monotonic()
        self.page.goto(
            f"{self.lab.url}/lab/tree/{root_relative(self.lab, self.name)}?reset&token={self.lab.token}"
        )
        self.page.wait_for_function(
            f"(name) => window.jupyterapp && {PANEL} && {PANEL}.context && "
            f"{PANEL}.context.path === name && {PANEL}.context.isReady && {PANEL}.sessionContext",
            arg=root_relative(self.lab, self.name),
            timeout=START_TIMEOUT_S * 1000,
        )
        self.wait_idle(steady=2.0)  # the kernel's info reply rewrites kernelspec and language_info
        self.timings["open_s"] = time.monotonic() - start

    def run_all(self, timeout: float = 600.0) -> None:
        """Run > Run All Cells from the menu bar, then wait until every cell has run."""
        start = time.monotonic()
        self.page.locator(".lm-MenuBar-itemLabel:text-is('Run')").click()
        self.page.locator(".lm-Menu-itemLabel:text-is('Run All Cells')").click()
        self.wait_idle(timeout=timeout, steady=2.0)
        self.timings["run_all_s"] = time.monotonic() - start

    def execution_counts(self) -> list[int | None]:
        """Execution count of every code cell, in order."""
        return self.page.evaluate(f"""() => {{
            const counts = [], cells = {PANEL}.model.cells;
            for (let i = 0; i < cells.length; i++) {{
                if (cells.get(i).type === 'code') counts.push(cells.get(i).executionCount);
            }}
            return counts;
        }}""")

    # -- checks
    def problems(self) -> list[str]:
        """Tracebacks and stderr anywhere in the notebook's outputs, widget outputs included."""
        return self.page.evaluate(PROBLEMS_JS)

    def scaled_figures(self) -> list[str]:
        """Figures JupyterLab shows narrower than they are (it scales wide images to fit)."""
        self.page.wait_for_function(IMAGES_LOADED_JS, timeout=60_000)
        return self.page.evaluate(SCALED_FIGURES_JS)

    def layout_problems(self, explorer) -> list[str]:
        """Cut labels and readouts, and slider tracks narrower than ``MIN_TRACK_PX``, of an explorer."""
        return explorer.evaluate(LAYOUT_JS, MIN_TRACK_PX)

    def change(self, explorer, control: str, how: str, act, timeout: float = KERNEL_TIMEOUT_S) -> Redraw:
        """Do ``act()`` to one control of ``explorer`` and wait for the kernel to settle.

        Returns:
            How many distinct new figures the explorer showed (1 when it recomputed once), whether
            the last one differs from the figure before, the seconds from the change to the first
            new figure, and the output's text after.
        """
        out = explorer.locator(".widget-output").first
        out.evaluate(WATCH_JS)
        act()
        start = time.monotonic()
        first = idle_since = None
        # a change reaches the kernel within milliseconds and the figure is shown before the kernel
        # is idle again: idle for NO_REDRAW_S in a row with nothing new shown means no redraw
        while first is None and time.monotonic() < start + timeout:
            if out.evaluate(REDRAWS_JS)["redraws"]:
                first = time.monotonic() - start
                break
            state, now = self.state(), time.monotonic()
            idle = state["kernel"] == "idle" and state["running"] == 0
            idle_since = (idle_since or now) if idle else None
            if idle_since is not None and now - idle_since > NO_REDRAW_S:
                break
            time.sleep(0.1)
        # a slider that updates while dragged queues its next value as soon as the kernel is idle
        self.wait_idle(timeout=timeout, steady=0.5)
        seen = out.evaluate(REDRAWS_JS)
        before = out.evaluate("(out) => out.__before")
        return Redraw(
            control,
            how,
            seen["redraws"],
            seen["src"] != before,
            float("nan") if first is None else first,
            seen["text"],
        )


@pytest.fixture
def notebook(page, lab):
    """``notebook(name)``: a ``Notebook`` on the test's page."""
    return lambda name: Notebook(page, lab, name)
