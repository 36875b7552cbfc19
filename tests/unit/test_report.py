"""The HTML report of hand-made run and sweep folders: pages, links, tables, plots (no simulator)."""

from __future__ import annotations

import csv
import shutil
import json
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import cv2
import numpy as np
import pytest

from harness.commands.cli import main
from harness.config.load import dump_resolved
from harness.config.schema import ExperimentConfig, PegArrayWorld
from harness.core.errors import HarnessError
from harness.experiment.report import write_report
from harness.experiment.report.figures import rock_footprints
from harness.experiment.tables import TRIAL_COLUMNS
from harness.experiment.video import open_frame_writer
from harness.sim.timeseries import TrialSeries

WORLD_SEED = 5
TRIALS = {"NC_p00_r00": "ok", "DS_p00_r00": "failed"}


class _Links(HTMLParser):
    """Every href/src of a page, the table rows by id, and the text."""

    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []
        self.row_ids: dict[str, list[str]] = {}
        self.headers: dict[str, list[str]] = {}
        self.text: list[str] = []
        self._table: str | None = None
        self._in_th = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("href", "src"):
            if key in a:
                self.links.append(a[key])
        if tag == "table":
            self._table = a.get("id")
        if tag == "tr" and "data-id" in a and self._table:
            self.row_ids.setdefault(self._table, []).append(a["data-id"])
        self._in_th = tag == "th"

    def handle_endtag(self, tag):
        if tag == "th":
            self._in_th = False

    def handle_data(self, data):
        self.text.append(data)
        if self._in_th and self._table and data.strip():
            self.headers.setdefault(self._table, []).append(data.strip())


def _parse(page: Path) -> _Links:
    parser = _Links()
    parser.feed(page.read_text(encoding="utf-8"))
    return parser


def _assert_links_resolve(page: Path) -> _Links:
    parsed = _parse(page)
    for link in parsed.links:
        parts = urlsplit(link)
        if parts.scheme == "data":  # the empty favicon (spares the browser a request for /favicon.ico)
            continue
        assert not parts.scheme and not link.startswith("/"), f"{page.name}: non-relative link {link}"
        target = (page.parent / unquote(parts.path)).resolve()
        assert target.exists(), f"{page}: broken link {link}"
    return parsed


def _series(n: int = 120) -> TrialSeries:
    ts = TrialSeries.allocate(n, 16, 4, 3)
    ts.t[:] = np.arange(n) / 60.0
    ts.centroid[:, 0] = np.linspace(0.0, 0.4, n)
    ts.centroid[:, 1] = 0.05 * np.sin(np.linspace(0, 6, n))
    for plane in (ts.lateral, ts.dorsal):
        plane.mode[:] = 0
        plane.mode[n // 3 :, 0] = 1
        plane.mode[2 * n // 3 :, 1] = 2
        plane.mode[:, -1] = -1
        plane.window_id[:] = np.arange(plane.mode.shape[1])
    return ts


def _make_run(folder: Path, extra_summary: bool = True) -> Path:
    cfg = ExperimentConfig(name="handmade", controllers=["NC", "DS"], world=PegArrayWorld(region_m=[2.0, 2.0], density_per_m2=3.0))
    folder.mkdir(parents=True)
    (folder / "config.resolved.yaml").write_text(dump_resolved(cfg), encoding="utf-8")
    (folder / "manifest.json").write_text(json.dumps({"experiment": "handmade", "git_commit": "abc123", "versions": {"numpy": "2"}, "argv": ["harness", "run"]}))
    rows = []
    for trial_id, status in TRIALS.items():
        controller = trial_id.split("_")[0]
        trial_dir = folder / "trials" / trial_id
        trial_dir.mkdir(parents=True)
        record = {
            "trial_id": trial_id, "controller": controller, "pose": 0, "repeat": 0, "world": "peg_array",
            "world_seed": WORLD_SEED, "status": status, "reason": "link launched <fast>" if status == "failed" else None,
            "metrics": {"sim_s": 2.0, "velocity_bl_per_min": 1.25, "displacement_m": 0.04}, "error": None,
        }  # fmt: skip
        if status == "ok":
            np.savez(trial_dir / "timeseries.npz", **_series().to_arrays())
            writer = open_frame_writer(trial_dir / "video.webm", "webm", 10.0, 64, 48)
            for k in range(5):
                writer.write(np.full((48, 64, 3), 40 * k, dtype=np.uint8))
            writer.close()
            record["video"] = {"status": "ok", "file": "video.webm", "frames": 5, "error": None}
        (trial_dir / "trial.json").write_text(json.dumps(record))
        row = {c: "" for c in TRIAL_COLUMNS}
        row.update(trial_id=trial_id, controller=controller, pose=0, repeat=0, status=status, velocity_bl_per_min=1.25, reason=record["reason"] or "")
        rows.append(row)
    with open(folder / "trials.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=TRIAL_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    header = "controller,pose_0,mean,std" + (",diff_vs_NC,ci_low_vs_NC,ci_high_vs_NC" if extra_summary else "")
    lines = [header, "NC,1.25,1.25,nan" + (",,," if extra_summary else ""), "DS,1.5,1.5,nan" + (",0.25,-0.1,0.6" if extra_summary else "")]
    (folder / "summary.csv").write_text("\n".join(lines) + "\n")
    cv2.imwrite(str(folder / "fig5_velocity.png"), np.full((30, 40, 3), 200, np.uint8))
    return folder


def test_run_report_pages_tables_and_links(tmp_path: Path) -> None:
    run = _make_run(tmp_path / "run")
    index = write_report(run, tmp_path / "cache")
    assert index == run / "report" / "index.html"
    page = _assert_links_resolve(index)
    assert page.row_ids["trial-table"] == list(TRIALS)
    assert {"diff_vs_NC", "ci_low_vs_NC", "ci_high_vs_NC"} <= set(page.headers["summary-table"])
    assert {"trial", "velocity [BL/min]", "displacement [m]"} <= set(page.headers["trial-table"])  # units, not keys
    assert 'data-key="velocity_bl_per_min"' in index.read_text()
    assert "compare/index.html" in page.links and (run / "report" / "compare" / "forest.png").is_file()
    text = " ".join(page.text)
    assert "link launched <fast>" in text  # the failed trial's reason, escaped in the HTML
    assert "link launched &lt;fast&gt;" in index.read_text()
    assert "abc123" in text and "trials/DS_p00_r00.html" in page.links
    for trial_id in TRIALS:
        trial_page = _assert_links_resolve(run / "report" / "trials" / f"{trial_id}.html")
        assert "../index.html" in trial_page.links
    ok_page = (run / "report" / "trials" / "NC_p00_r00.html").read_text()
    assert '<video id="trial-video"' in ok_page and 'src="../../trials/NC_p00_r00/video.webm"' in ok_page
    figures = run / "report" / "trials" / "NC_p00_r00"
    for name in ("modes.png", "path.png", "absition.png"):  # absition drawn: the trial folder has none
        image = cv2.imread(str(figures / name))
        assert image is not None and image.shape[0] > 100 and image.std() > 5
    assert "No timeseries.npz" in (run / "report" / "trials" / "DS_p00_r00.html").read_text()


def test_report_plots_are_redrawn_only_when_stale(tmp_path: Path) -> None:
    run = _make_run(tmp_path / "run")
    write_report(run, tmp_path / "cache")
    modes = run / "report" / "trials" / "NC_p00_r00" / "modes.png"
    before = modes.stat().st_mtime_ns
    write_report(run, tmp_path / "cache")
    assert modes.stat().st_mtime_ns == before


def test_sweep_report_links_each_point_report(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    ids = ["stiffness=4__a1b2c3", "stiffness=6__d4e5f6"]
    for pid in ids:
        _make_run(sweep / "points" / pid, extra_summary=False)
    (sweep / "sweep.resolved.yaml").write_text("name: sweep\ngrid:\n  controller.lateral.stiffness: [4, 6]\n")
    (sweep / "points.csv").write_text("point_id,stiffness,DS_mean\n" + "".join(f"{pid},{4 + 2 * i},{1.0 + i}\n" for i, pid in enumerate(ids)))
    cv2.imwrite(str(sweep / "heatmap_DS_mean.png"), np.full((30, 40, 3), 120, np.uint8))
    index = write_report(sweep, tmp_path / "cache")
    page = _assert_links_resolve(index)
    assert page.row_ids["points-table"] == ids
    assert "../heatmap_DS_mean.png" in page.links
    for pid in ids:
        assert f"../points/{pid}/report/index.html" in page.links
        point_index = _assert_links_resolve(sweep / "points" / pid / "report" / "index.html")
        assert "../../../report/index.html" in point_index.links


def test_report_command_and_bad_folder(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    run = _make_run(tmp_path / "run")
    assert main(["--cache-dir", str(tmp_path / "cache"), "report", str(run), "--open"]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == f"report: {run / 'report' / 'index.html'}"
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(HarnessError, match="not a results folder"):
        write_report(empty)
    assert main(["report", str(tmp_path / "missing")]) == 2


def test_report_of_a_folder_with_only_its_tables(tmp_path: Path) -> None:
    run = _make_run(tmp_path / "run")
    shutil.rmtree(run / "trials" / "DS_p00_r00")  # one trial's folder kept, one gone
    page = _assert_links_resolve(write_report(run, tmp_path / "cache"))
    assert page.row_ids["trial-table"] == list(TRIALS)  # both rows, from trials.csv
    assert "trials/NC_p00_r00.html" in page.links and "trials/DS_p00_r00.html" not in page.links
    assert "1 of 2 trials have no folder under trials/" in " ".join(page.text)
    assert not (run / "report" / "trials" / "DS_p00_r00.html").exists()


def _committed_folders(root: Path) -> list[Path]:
    """Every run or sweep folder committed under results/ (a sweep's points come with it)."""
    folders = set()
    for table in sorted(root.glob("results/**/trials.csv")) + sorted(root.glob("results/**/points.csv")):
        folder = table.parent
        if not any((parent / "points.csv").is_file() for parent in folder.parents):
            folders.add(folder)
    return sorted(folders)


def test_report_of_every_committed_results_folder(repo_root: Path, tmp_path: Path) -> None:
    """A copy of each committed folder, its trial folders and reports left out as a fresh clone
    has them, gets a report whose links all resolve."""
    folders = _committed_folders(repo_root)
    assert len(folders) >= 20
    ignore = shutil.ignore_patterns("trials", "report", "*.npz", "*.webm", "*.mp4")
    for folder in folders:
        copy = tmp_path / folder.relative_to(repo_root)
        shutil.copytree(folder, copy, ignore=ignore)
        assert main(["--cache-dir", str(tmp_path / "cache"), "report", str(copy)]) == 0, folder
        _assert_links_resolve(copy / "report" / "index.html")


def test_rock_footprint_is_the_projected_hull() -> None:
    cube = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.1, 0.1) for z in (-0.05, 0.05)])
    quarter_turn_z = np.array([0.0, 0.0, np.sin(np.pi / 8), np.cos(np.pi / 8)])  # 45 degrees about z
    (footprint,) = rock_footprints([cube], np.array([[1.0, 2.0, 0.3]]), quarter_turn_z[None])
    assert len(footprint) == 4
    assert np.allclose(footprint.mean(axis=0), [1.0, 2.0])
    assert np.allclose(np.sort(np.abs(footprint - [1.0, 2.0]).max(axis=0)), [0.1 * np.sqrt(2)] * 2)


def test_templates_ship_as_package_data(repo_root: Path) -> None:
    text = (repo_root / "pyproject.toml").read_text()
    assert '"harness.experiment.report" = ["templates/*.html", "static/*.css", "static/*.js"]' in text
    assert sorted(p.name for p in (repo_root / "harness/experiment/report/templates").glob("*.html")) == [
        "base.html", "macros.html", "run.html", "sweep.html", "trial.html",
    ]  # fmt: skip


def test_a_design_over_piles_shows_its_further_pairs_and_variance_components(repo_root: Path, tmp_path: Path) -> None:
    """The committed region run (4 piles, a variant, a further pair): its report shows the per-pile
    columns, the further pairs and the variance components, and links their CSVs."""
    copy = tmp_path / "region"
    shutil.copytree(repo_root / "results" / "region" / "run", copy, ignore=shutil.ignore_patterns("trials", "report"))
    assert main(["--cache-dir", str(tmp_path / "cache"), "report", str(copy)]) == 0
    page = _Links()
    page.feed((copy / "report" / "index.html").read_text(encoding="utf-8"))
    assert "pile 0 [BL/min]" in page.headers["summary-table"]
    assert len(page.text) and "Further pairs (" in "".join(page.text) and "Variance components over piles" in "".join(page.text)
    assert page.headers["pairs-table"][:3] == ["controller", "reference", "pairs"]
    assert page.headers["components-table"][:3] == ["controller", "reference", "piles"]
    assert "../pairs.csv" in page.links and "../components.csv" in page.links
