"""`mirosot report` and the Fig. 7-11 plots: from a real (tiny) training run."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import pytest

from host_trainer.evaluation.evaluate import PAPER_TABLE1
from host_trainer.evaluation.plots import FIGURES, load_metrics, write_plots
from host_trainer.method.config import TrainConfig
from host_trainer.tools.report import TRAIN_LOG, untrained_tables
from host_trainer.tools.report_html import SECTIONS, verdict
from mirosot.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


TINY = """seed = 2
matches = 1
trials = 2
trial_seconds = 4.0
eval_period = 1
checkpoint_period = 1
sharing_period = 1
n_joint_teammates = 1
curriculum = ["tier1", "tier2"]
promote_min_trials = 1
promote_win_rate = 0.0
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny run trained by the CLI (so it holds train_command.json), then its report."""
    d = tmp_path_factory.mktemp("tiny")
    (d / "tiny.toml").write_text(TINY)
    assert main(["train", "--config", str(d / "tiny.toml"), "--out", str(d / "run"),
                 "--no-progress"]) == 0
    return d / "run"


@pytest.fixture(scope="module")
def report_dir(run_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report") / "r"
    assert main(["report", str(run_dir), "--out", str(out), "--matches", "2",
                 "--seconds", "4", "--references", "tier1", "--workers", "1"]) == 0
    return out


def test_plots_from_metrics(run_dir: Path, tmp_path: Path) -> None:
    rows = load_metrics(run_dir)
    assert len(rows) == 2
    paths = write_plots(rows, tmp_path)
    assert sorted(p.name for p in paths) == sorted(FIGURES)
    for p in paths:
        assert p.read_bytes()[:8] == PNG and p.stat().st_size > 5000


def test_plots_accept_csv_and_undefined_values(tmp_path: Path) -> None:
    (tmp_path / "metrics.csv").write_text(
        "trial,tier,prediction_accuracy,goal_diff_per_match,possession,ball_in_opponent_half,"
        "success_clear,success_intercept,success_shoot,success_pass\n"
        "10,tier1,nan,0.5,0.6,0.4,nan,0.2,0.1,0.0\n20,tier2,0.7,-1,0.5,0.5,0.3,nan,0.2,0.1\n")
    rows = load_metrics(tmp_path)
    assert rows[0]["prediction_accuracy"] is None and rows[1]["tier"] == "tier2"
    assert len(write_plots(rows, tmp_path / "png")) == 5


def test_no_metrics_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ValueError, match="no metrics"):
        load_metrics(tmp_path)
    (tmp_path / "metrics.json").write_text("[]")
    with pytest.raises(ValueError, match="no evaluation period"):
        load_metrics(tmp_path)
    assert main(["report", str(tmp_path / "none"), "--out", str(tmp_path / "r")]) == 2
    assert "mirosot report:" in capsys.readouterr().err


def test_report_directory(report_dir: Path) -> None:
    out = report_dir
    md = (out / "report.md").read_text()
    assert "Table 1" in md and all(f"| {t} |" in md for t in ("tier1", "tier2", "tier3",
                                                                "tier4"))
    for name in FIGURES:
        assert f"({name})" in md and (out / name).read_bytes()[:8] == PNG
    page = (out / "replay.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "tier1" in page
    assert "<img" in (out / "report.html").read_text()
    ev = json.loads((out / "eval.json").read_text())
    assert set(ev["opponents"]) == {"tier1", "tier2", "tier3", "tier4"}
    q = json.loads((out / "quantize.json").read_text())
    assert q["decisions"] > 0 and 0.0 <= q["agreement"] <= 1.0
    assert (out / "team.bin").stat().st_size > 0
    assert (out / "replay_poster.png").read_bytes()[:8] == PNG
    refs = json.loads((out / "references.json").read_text())
    assert set(refs) == {"untrained", "default"}
    for r in refs.values():  # the same seeds and matches as the team's evaluation
        assert set(r["opponents"]) == {"tier1"}
        assert (r["matches"], r["seed"], r["seconds"]) == (ev["matches"], ev["seed"],
                                                          ev["seconds"])
        assert len(r["opponents"]["tier1"]["goal_diff_ci95"]) == 2
    assert refs["untrained"]["tables_sha256"] != ev["tables_sha256"]


class Page(HTMLParser):
    """The report page's structure: headings in order, each element's enclosing section,
    the tables' rows (class, cell texts), images, links, figures and their captions."""

    def __init__(self) -> None:
        super().__init__()
        self.section: str | None = None
        self.h2: list[tuple[str | None, str]] = []
        self.tables: dict[str, list[tuple[str, list[str]]]] = {}
        self.images: list[tuple[str | None, str]] = []
        self.links: list[str] = []
        self.figures: list[dict[str, str]] = []
        self.tags: list[str] = []
        self.meta: list[dict[str, str]] = []
        self._text: list[str] | None = None
        self._table: str | None = None
        self._row: tuple[str, list[str]] | None = None
        self._cell: list[str] | None = None
        self._caption: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        self.tags.append(tag)
        if tag == "br":
            self.handle_data(" ")
        if tag == "section":
            self.section = a.get("id")
        elif tag == "h2":
            self._text = []
        elif tag == "table":
            self._table = a.get("id") or f"anon{len(self.tables)}"
            self.tables[self._table] = []
        elif tag == "tr" and self._table is not None:
            self._row = (a.get("class", ""), [])
        elif tag in ("td", "th") and self._row is not None:
            self._cell = []
        elif tag == "img":
            self.images.append((self.section, a["src"]))
        elif tag == "a":
            self.links.append(a.get("href", ""))
        elif tag == "figure":
            self.figures.append({"id": a.get("id", ""), "section": self.section or "",
                                 "img": "", "caption": "", "numbers": ""})
        elif tag == "figcaption":
            self._caption = []
        elif tag == "meta":
            self.meta.append(a)
        if tag == "img" and self.figures and not self.figures[-1]["img"]:
            self.figures[-1]["img"] = a["src"]
        if tag == "table" and self.figures and self.section == "curves":
            self.figures[-1]["numbers"] = self._table or ""

    def handle_endtag(self, tag: str) -> None:
        if tag == "h2" and self._text is not None:
            self.h2.append((self.section, "".join(self._text)))
            self._text = None
        elif tag in ("td", "th") and self._cell is not None and self._row is not None:
            self._row[1].append(" ".join("".join(self._cell).split()))
            self._cell = None
        elif tag == "tr" and self._row is not None and self._table is not None:
            self.tables[self._table].append(self._row)
            self._row = None
        elif tag == "table":
            self._table = None
        elif tag == "figcaption" and self._caption is not None:
            self.figures[-1]["caption"] = "".join(self._caption)
            self._caption = None
        elif tag == "section":
            self.section = None

    def handle_data(self, data: str) -> None:
        for buf in (self._text, self._cell, self._caption):
            if buf is not None:
                buf.append(data)


def parse_page(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    return page


def test_report_page_structure(report_dir: Path) -> None:
    """report.html: the sections in order; Table 1 row for row beside the paper's; the five
    figures under the learning curves, each with its caption and numbers; the references;
    the poster linked to the replay; the config and the commands; nothing from the network."""
    page = parse_page(report_dir / "report.html")
    ev = json.loads((report_dir / "eval.json").read_text())
    assert [s for s, _ in page.h2] == [k for k, _ in SECTIONS]
    assert [t for _, t in page.h2] == [t for _, t in SECTIONS]
    assert "script" not in page.tags  # a plain page
    assert any(m.get("name") == "viewport" and "device-width" in m.get("content", "")
               for m in page.meta)
    for src in [s for _, s in page.images] + page.links:  # only files of the directory
        assert not src.startswith(("http:", "https:", "//", "/", "file:")), src
        if not src.startswith("#"):
            assert (report_dir / src).is_file(), src
    # Table 1: our row for each tier, then the paper's row for its opponent, same columns
    rows = page.tables["table1-paper"]
    assert len(rows) == 1 + 2 * len(PAPER_TABLE1)
    head = rows[0][1]
    assert head[1:] == ["Prediction %", "Clearance %", "Intercept %", "Shoot %", "Pass %"]
    for i, (tier, (opp, paper)) in enumerate(zip(ev["opponents"], PAPER_TABLE1.items(),
                                                 strict=True)):
        ours, theirs = rows[1 + 2 * i], rows[2 + 2 * i]
        assert "ours" in ours[0] and ours[1][0] == f"this run vs {tier}"
        assert "paper" in theirs[0] and theirs[1][0] == f"paper vs {opp}"
        assert theirs[1][1:] == [f"{v:.1f}" for v in paper]
        m = ev["opponents"][tier]
        want = "-" if m["prediction_accuracy"] is None else f"{100 * m['prediction_accuracy']:.1f}"
        assert ours[1][1] == want and len(ours[1]) == len(head)
        shoot = m["success"]["shoot"]
        assert ours[1][4].startswith("-" if shoot is None else f"{100 * shoot:.1f}")
        assert ours[1][4].endswith(f"of {m['attempts']['shoot']}")
    assert [r[1][0] for r in page.tables["table1-matches"][1:]] == list(ev["opponents"])
    # the comparison: every opponent, the team and both references, with the intervals
    comp = page.tables["comparison"]
    assert comp[0][1] == ["Opponent", "this run", "untrained start", "shipped default"]
    assert [r[1][0] for r in comp[1:]] == list(ev["opponents"])
    refs = json.loads((report_dir / "references.json").read_text())
    t1 = comp[1][1]
    for cell, m in zip(t1[1:], (ev["opponents"]["tier1"], refs["untrained"]["opponents"]["tier1"],
                                refs["default"]["opponents"]["tier1"]), strict=True):
        lo, hi = m["goal_diff_ci95"]
        assert cell.startswith(f"{m['goal_diff_per_match']:+.2f} [{lo:+.2f}, {hi:+.2f}]"), cell
        assert f"{m['goals_for']}:{m['goals_against']}" in cell
    assert all(c == "-" for r in comp[2:] for c in r[1][2:])  # references played tier1 only
    # the figures: under the learning curves, in order, captioned, with their numbers
    assert [f["img"] for f in page.figures] == list(FIGURES)
    for f, (title, keys, _) in zip(page.figures, FIGURES.values(), strict=True):
        assert f["section"] == "curves" and f["caption"].startswith(title)
        numbers = page.tables[f["numbers"]]
        assert numbers[0][1][:2] == ["trial", "tier"] and len(numbers[0][1]) == 2 + len(keys)
        assert len(numbers) == 1 + 2  # the tiny run's two evaluation periods
    assert [s for s, src in page.images if src == "replay_poster.png"] == ["replay"]
    assert "replay.html" in page.links
    text = (report_dir / "report.html").read_text(encoding="utf-8")
    assert "mirosot train --config" in text and "mirosot report" in text
    assert 'id="config"' in text and "n_joint_teammates = 1" in text


def test_verdict_reads_the_interval() -> None:
    def result(ci: list[float] | None) -> dict[str, object]:
        return {"matches": 8, "seconds": 60.0, "opponents": {"tier1": {
            "goals_for": 9, "goals_against": 2, "goal_diff_per_match": 0.875,
            "goal_diff_ci95": ci}}}

    assert verdict(result([0.1, 1.6]))[0] == "yes"
    assert verdict(result([-0.2, 1.9])) == ("no", verdict(result([-0.2, 1.9]))[1])
    assert "Not resolved" in verdict(result([-0.2, 1.9]))[1]
    assert "loses" in verdict(result([-1.5, -0.1]))[1]
    assert "no interval" in verdict(result(None))[1]


def test_train_log_and_untrained_start(run_dir: Path) -> None:
    log = json.loads((run_dir / TRAIN_LOG).read_text())
    assert len(log) == 1 and log[0]["trials"] == 2 and log[0]["seconds"] > 0
    assert log[0]["command"].split()[:3] == ["mirosot", "train", "--config"]
    cfg = TrainConfig.from_dict(json.loads((run_dir / "config.json").read_text()))
    from engine_c.tables import read_tables

    t = read_tables(untrained_tables(cfg))
    assert t.q_raw is not None and not t.q_raw.any()  # zero q, as the run started
    assert sum(s.shape[0] for s in t.pnn_samples) == 0


def screenshot(page: Path, width: int, out: Path) -> Path:
    """A headless Chromium screenshot of `page` at `width` px (tall enough for the top)."""
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    assert exe is not None
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                        "--no-first-run", "--disable-background-networking",
                        "--disable-component-update", "--disable-sync",
                        f"--user-data-dir={profile}", f"--window-size={width},2400",
                        f"--screenshot={out}", page.resolve().as_uri()],
                       check=True, capture_output=True, timeout=120)
    return out


@pytest.mark.skipif(shutil.which("chromium") is None and shutil.which("chromium-browser")
                    is None, reason="Chromium not found: the page's structure is checked by "
                                    "test_report_page_structure (html.parser) alone")
@pytest.mark.parametrize("width", [1200, 390])
def test_report_renders_in_chromium(report_dir: Path, tmp_path: Path, width: int) -> None:
    """The page as a browser draws it, at a desktop and at a phone width: the picture has
    the window's size, is not blank, and the page does not scroll sideways at the phone
    width (its own content fits; wide tables scroll inside their boxes)."""
    import matplotlib.image

    png = screenshot(report_dir / "report.html", width, tmp_path / f"shot{width}.png")
    img = matplotlib.image.imread(png)
    assert img.shape[:2] == (2400, width)
    rgb = img[..., :3]
    assert rgb.std() > 0.05  # text, tables and figures, not an empty page
    # the figure of Fig. 7 or the tables reach the middle band: something drawn there
    assert rgb[800:1600].std() > 0.02
    # laid out at this width (headless Chromium's window is at least 500 px wide, so the
    # probe fixes the page's own width), no element sticks out sideways: wide tables
    # scroll inside their boxes, figures shrink
    probe = tmp_path / "probe"
    shutil.copytree(report_dir, probe)
    page = probe / "report.html"
    script = (f"<style>html{{width:{width}px}}</style><script>const bad = [];"
              "for (const e of document.querySelectorAll('body *')) {"
              f"  if (e.getBoundingClientRect().right > {width} + 1 && !e.closest('.scroll'))"
              "    bad.push(e.tagName + '.' + e.className);"
              "} document.body.dataset.wide = bad.length + ':' + bad.slice(0, 5).join(' ');"
              "</script></body>")
    page.write_text(page.read_text(encoding="utf-8").replace("</body>", script),
                    encoding="utf-8")
    exe = shutil.which("chromium") or shutil.which("chromium-browser") or "chromium"
    with tempfile.TemporaryDirectory() as profile:
        dom = subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu",
                              "--no-first-run", "--disable-background-networking",
                              f"--user-data-dir={profile}", f"--window-size={width},2400",
                              "--dump-dom", page.as_uri()],
                             capture_output=True, text=True, timeout=120, check=True).stdout
    found = re.search(r'data-wide="([^"]*)"', dom)
    assert found is not None, dom[:500]
    assert found.group(1).startswith("0:"), found.group(1)
