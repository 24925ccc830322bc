"""The docs, checked: every internal link resolves, and every fenced ``bt-seek`` command of README.md
and docs/ runs (with small sizes where a command would take minutes), or is listed below with the
reason it cannot run here. docs/tutorial.md's commands are run, output and all, by test_tutorial.py.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT, free_udp_port

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SEED_DATA = ROOT.parent / "shared" / "seed-data"

# -- links ------------------------------------------------------------------------------------------

_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces made '-'."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    return {slug(h) for h in re.findall(r"^#+ (.+)$", text, flags=re.M)}


def broken_links(page: Path) -> list[str]:
    """Every relative link of ``page`` whose file or heading does not exist."""
    out = []
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    for target in _LINK.findall(text):
        if re.match(r"^[a-z]+:", target):
            continue  # http(s), mailto: not checked here (no internet)
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            out.append(f"{page.name}: {target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            out.append(f"{page.name}: {target}: no heading #{anchor} in {dest.name}")
    return out


def test_every_internal_link_of_the_docs_resolves():
    assert [p for page in PAGES for p in broken_links(page)] == []


def test_the_link_check_catches_a_missing_file_and_a_missing_heading(tmp_path):
    (tmp_path / "b.md").write_text("# Real heading\n")
    page = tmp_path / "a.md"
    page.write_text("[ok](b.md#real-heading) [gone](c.md) [typo](b.md#real-headin) [web](https://x.org/y)\n")
    assert broken_links(page) == ["a.md: c.md: no such file", "a.md: b.md#real-headin: no heading #real-headin in b.md"]


# -- commands ---------------------------------------------------------------------------------------

#: commands that cannot run on this machine, each with the reason; any other fenced command must run
NOT_HERE = {
    "--uri radio://": "needs a Crazyflie and a Crazyradio",
    "--backend ray --address auto": "needs a running Ray cluster",
    "--backend ray": "starts a local Ray, minutes of start-up; tests/test_sweep.py runs the Ray backend",
    "--rerun": "spawns the Rerun viewer, which needs a display",
    "bt-seek view ": "opens the Rerun viewer (or serves it until stopped); tests/test_recording.py runs view --web",
    "bt-seek cfsim TREE": "a synopsis, not a command",
    "bt-seek new sensor": "writes a plugin package to pip-install; tests/test_scaffold.py builds, installs and runs one",
    "bt-seek-humidity/trees": "needs the package that `bt-seek new sensor` writes, installed",
    "--into bt-seek-gas": "adds to the package `bt-seek new sensor` writes; tests/test_scaffold.py writes one, adds two "
                          "behaviours, installs it and runs its tests and trees",
    "--groot2-wait": "waits for a Groot2 client; tests/test_groot2.py runs it with one",
    "co2": "needs `pip install -e docs/examples/bt-seek-co2`; tests/test_sensor_plugins.py installs it and runs these",
}
#: commands that need the seed data beside the repository (run when it is there)
NEEDS_SEED_DATA = "../shared/seed-data"


def commands(page: Path) -> list[str]:
    """The ``bt-seek`` command lines of a page's fenced blocks (continuations joined, prompts and
    comments dropped); output lines such as ``bt-seek: error: ...`` are not commands."""
    out = []
    for block in re.findall(r"```[a-z]*\n(.*?)```", page.read_text(), flags=re.S):
        lines = block.splitlines()
        i = 0
        while i < len(lines):
            line = lines[i].strip()
            while line.endswith("\\") and i + 1 < len(lines):
                i += 1
                line = line[:-1].rstrip() + " " + lines[i].strip()
            i += 1
            line = line.removeprefix("$ ")
            if re.match(r"^(bt-seek|python -m bt_seek)( |$)", line):
                out.append(line)
    return out


def small(cmd: str) -> str:
    """The command (comment dropped) with sizes a test can afford: sweeps of 4 episodes of at most 60 s, tunes of two
    trials, runs of 30 s, and 15 s of a flight through cfsim, which goes in real time (the tutorial's test flies one
    for 30 s)."""
    line = re.sub(r"--episodes \d+", "--episodes 4", cmd.split(" #")[0].strip())
    if line.startswith("bt-seek tune"):  # two short trials, and four held-out episodes
        line = re.sub(r" --(trials|holdout-episodes) \d+", "", line)
        line += " --trials 2 --holdout-episodes 4 --rungs 1 --set run.max_time=30" + \
            ("" if "--episodes" in line else " --episodes 4")
    if "--world crazyflie" in line and "--max-time" not in line:
        line += " --max-time 15"
    elif re.match(r"^(bt-seek|python -m bt_seek) run ", line) and "--max-time" not in line and "--world replay" not in line:
        line += " --max-time 30"  # the command runs as written; the first 30 s show it does
    if line.startswith("bt-seek sweep") and "run.max_time" not in line:
        line += " --set run.max_time=60"
    return line


def why_not(cmd: str) -> str | None:
    for needle, reason in NOT_HERE.items():
        if needle in cmd:
            return reason
    if NEEDS_SEED_DATA in cmd and not SEED_DATA.is_dir():
        return "needs ../shared/seed-data"
    return None


def workspace(tmp_path: Path) -> Path:
    """A folder laid out like the checkout (trees/, scenarios/, docs/examples/, ../shared beside it)."""
    ws = tmp_path / "repo"
    ws.mkdir()
    for name in ("trees", "scenarios"):
        (ws / name).symlink_to(ROOT / name)
    (ws / "docs").mkdir()
    (ws / "docs" / "examples").symlink_to(ROOT / "docs" / "examples")
    if SEED_DATA.is_dir():
        (tmp_path / "shared").symlink_to(SEED_DATA.parent)
    return ws


def run_page(page: Path, ws: Path) -> list[str]:
    """Run the page's commands in order in ``ws``; a command ending in `` &`` runs in the background
    until the page's commands are done. The failures, one line each."""
    exe = Path(sys.executable).with_name("bt-seek")
    env = dict(os.environ, PATH=f"{exe.parent}{os.pathsep}{os.environ.get('PATH', '')}")
    port = free_udp_port(10)  # the pages' 19850-19859: a drone, or a swarm's (cfsim --drones), here port+0..9
    failures, background = [], []
    try:
        for cmd in commands(page):
            if why_not(cmd):
                continue
            line = re.sub(r"\b1985(\d)\b", lambda m: str(port + int(m.group(1))), small(cmd))  # run by bash: globs expanded
            if line.endswith("&"):
                log = ws / f"background-{len(background)}.log"
                with log.open("w") as sink:
                    background.append(subprocess.Popen(["bash", "-c", "exec " + line[:-1]], cwd=ws, env=env,
                                                       stdout=sink, stderr=subprocess.STDOUT))
                deadline = time.monotonic() + 120  # as the pages say: wait until the peer says it is serving
                while "serving" not in log.read_text() and background[-1].poll() is None and \
                        time.monotonic() < deadline:
                    time.sleep(0.1)
                if "serving" not in log.read_text():
                    failures.append(f"{page.name}: {cmd}: {log.read_text().strip() or 'never said it was serving'}")
                continue
            r = subprocess.run(["bash", "-c", line], cwd=ws, env=env, capture_output=True, text=True, timeout=600)
            if r.returncode != 0:
                last = (r.stderr.strip().splitlines() or ["(no output)"])[-1]
                failures.append(f"{page.name}: {cmd}: exit {r.returncode}: {last}")
    finally:
        for proc in background:
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
    return failures


DOC_PAGES = [p for p in PAGES if p.name != "tutorial.md" and commands(p)]


@pytest.mark.parametrize("page", DOC_PAGES, ids=[p.name for p in DOC_PAGES])
@pytest.mark.slow
def test_every_fenced_command_of_the_page_runs(tmp_path, page):
    if any("crazyflie" in c and "udp://" in c for c in commands(page)):
        pytest.importorskip("cflib")
    assert run_page(page, workspace(tmp_path)) == []


def test_the_pages_have_commands_and_every_exception_names_a_real_one():
    every = [c for p in PAGES for c in commands(p)]
    assert len(every) > 40
    for needle in NOT_HERE:
        assert any(needle in c for c in every), f"NOT_HERE lists {needle!r}, which no page has any more"


def test_a_broken_command_fails_the_page(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("```\nbt-seek run trees/heat.yaml --sed 5    # a typo\nbt-seek trees\n```\n")
    assert commands(page) == ["bt-seek run trees/heat.yaml --sed 5    # a typo", "bt-seek trees"]
    failures = run_page(page, workspace(tmp_path))
    assert len(failures) == 1 and "--sed 5" in failures[0] and "exit 2" in failures[0]


# -- the reference ----------------------------------------------------------------------------------

def scenario_keys(section: dict, prefix: str = "") -> set[str]:
    out = set()
    for key, value in section.items():
        out.add(prefix + key)
        if key == "random_obstacles" and isinstance(value, dict):
            out |= scenario_keys(value, "random_obstacles.")
    return out


def test_every_scenario_key_the_shipped_files_use_is_in_the_reference():
    import yaml

    reference = (ROOT / "docs" / "reference.md").read_text()
    used = set()
    for f in [*(ROOT / "trees").rglob("*.yaml"), *(ROOT / "scenarios").glob("*.yaml")]:
        doc = yaml.safe_load(f.read_text()) or {}
        used |= scenario_keys(doc.get("scenario") or {})
    assert {"arena", "source", "random_obstacles.passage", "random_obstacles.count"} <= used
    assert [k for k in sorted(used) if f"| `{k}` |" not in reference] == []


def test_the_reference_check_fails_when_a_declared_key_is_missing(monkeypatch):
    from bt_seek import Param
    from bt_seek.tree.docgen import reference
    from bt_seek.contracts.registry import registry

    sim = registry().load("world", "sim")
    committed = (ROOT / "docs" / "reference.md").read_text()
    assert reference() == committed
    monkeypatch.setattr(sim, "scenario_params", (*sim.scenario_params, Param("wind", float, 0.0, unit="m/s")))
    assert reference() != committed and "| `wind` | float | m/s |" in reference()


def test_the_tree_diagram_in_tree_files_is_drawn_from_the_tree():
    """docs/img/heat-tree.svg is Graphviz's drawing of heat-tree.dot, which is what `bt-seek show --dot`
    writes for trees/heat.yaml now (docs/make_tree_diagram.sh redraws both)."""
    from bt_seek.tree.builder import build_tree
    from bt_seek.contracts.registry import registry
    from bt_seek.tree.show import dot_tree
    from bt_seek.tree.treefile import load_tree_file

    tf = load_tree_file(ROOT / "trees" / "heat.yaml")
    dot = (ROOT / "docs" / "img" / "heat-tree.dot").read_text()
    assert dot == dot_tree(build_tree(tf, registry()).root, tf.name), "run docs/make_tree_diagram.sh"
    svg = (ROOT / "docs" / "img" / "heat-tree.svg").read_text()
    labels = re.findall(r'label="([^"]*)"', dot)
    assert len(labels) == 19 and all(f">{label.split(chr(92))[0]}</text>" in svg for label in labels)
    assert "(img/heat-tree.svg)" in (ROOT / "docs" / "tree-files.md").read_text()


# -- the figures ------------------------------------------------------------------------------------

sys.path.insert(0, str(ROOT / "bench"))
import figures  # noqa: E402  (bench/figures.py: the docs' tables from the benchmarks' files)


def test_every_figure_in_the_docs_is_made_from_its_benchmark_file():
    assert figures.problems() == []
    blocks = {m.group(1) for doc in figures.DOCS for m in figures.BLOCK.finditer(doc.read_text())}
    assert blocks == set(figures.RENDER)  # every renderer is used, and only those exist
    for path in sorted(figures.FIGURES.glob("*.json")):
        saved = figures.load(path.stem)
        assert saved["command"].startswith("python bench/") and "--write" in saved["command"], path.name
        assert re.fullmatch(r"[0-9a-f]{7}", saved["commit"]), f"{path.name}: measured on a changed checkout"
        assert saved["machine"]["reference_s"] > 0 and saved["date"], path.name


def test_the_figure_check_catches_a_typed_number_a_missing_file_and_a_table_outside_a_block(tmp_path, monkeypatch):
    page = tmp_path / "performance.md"  # named like a page whose tables must all be figures
    good = f"# P\n\n<!-- figure: bench_sweep -->\n{figures.render('bench_sweep')}<!-- end figure -->\n"
    page.write_text(good)
    assert figures.problems([page]) == []
    typed = re.sub(r"\| (\d+)\.(\d) \(", lambda m: f"| {int(m.group(1)) + 1}.{m.group(2)} (", good, count=1)
    assert typed != good
    page.write_text(typed)
    assert figures.problems([page]) == ["performance.md:3: figure 'bench_sweep' differs from docs/figures "
                                        "(run python bench/figures.py)"]
    page.write_text(good + "\n| a | typed |\n|---|---|\n")
    assert [p.split(": ")[0] for p in figures.problems([page])] == [f"performance.md:{good.count(chr(10)) + 2}",
                                                                   f"performance.md:{good.count(chr(10)) + 3}"]
    page.write_text("<!-- figure: bench_nothing -->\nx\n<!-- end figure -->\n")
    assert "unknown figure 'bench_nothing'" in figures.problems([page])[0]
    monkeypatch.setattr(figures, "FIGURES", tmp_path / "none")
    page.write_text(good)
    assert "cannot read the figure file" in figures.problems([page])[0]
    monkeypatch.undo()
    page.write_text(typed)
    assert figures.rewrite([page]) == [page] and page.read_text() == good  # the generator puts the file's figure back


def test_the_readme_quotes_what_the_main_job_prints(tmp_path):
    """The README's example output and the simulated length of seed 0 are what the commands print now."""
    ws = workspace(tmp_path)
    exe = str(Path(sys.executable).with_name("bt-seek"))
    readme = (ROOT / "README.md").read_text()
    five = subprocess.run([exe, "run", "trees/heat.yaml", "--seed", "5", "--no-rrd"], cwd=ws, capture_output=True,
                          text=True, timeout=300)
    assert five.returncode == 0, five.stderr
    line = five.stdout.strip().splitlines()[-1]
    assert line.startswith("found the source at ") and f"\n{line}\n" in readme, line
    zero = subprocess.run([exe, "run", "trees/heat.yaml", "--no-record"], cwd=ws, capture_output=True, text=True,
                          timeout=300)
    simulated = re.search(r"(\d+\.\d) s simulated", zero.stdout).group(1)
    assert f"({simulated} s simulated)" in readme
