"""``report --html``: one self-contained file, opened in headless Chromium (Debian's ``chromium``), which
must load every figure (naturalWidth > 0) and show every table; nothing is fetched from outside."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from scenario_files import lift_off
from suspension_sim.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
# run in the page after it loaded: what the reader sees, written into the DOM for --dump-dom
PROBE = """<script>
window.addEventListener("load", () => {
  const r = {images: [...document.images].map(i => [i.alt, i.complete, i.naturalWidth, i.naturalHeight]),
             tables: [...document.querySelectorAll("table")].map(t => [t.dataset.name || "", t.rows.length,
                                                                   t.rows[0].cells.length])};
  const pre = document.createElement("pre"); pre.id = "probe"; pre.textContent = JSON.stringify(r);
  document.body.appendChild(pre);
});
</script>"""


def rendered(html: Path) -> dict:
    """Open ``html`` (with the probe added) in headless Chromium; the probe's findings."""
    with tempfile.TemporaryDirectory(prefix="chromium_profile_") as profile:
        page = Path(profile) / "page.html"
        page.write_text(html.read_text().replace("</body>", PROBE + "</body>"))
        out = subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--virtual-time-budget=10000",
                              "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=180)
    m = re.search(r'<pre id="probe">(.*?)</pre>', out.stdout, re.S)
    assert m, f"chromium rendered no probe (exit {out.returncode}): {out.stderr[-2000:]}"
    return json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&").replace("&lt;", "<")
                      .replace("&gt;", ">"))


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium not installed "
                    "(Debian: apt-get update && apt-get install -y chromium)")
def test_html_report_renders_every_figure_and_table(tmp_path, capsys):
    sc = tmp_path / "lift.toml"
    sc.write_text(lift_off("html report", 0.2, 0.3))
    assert main(["run", str(sc), "-o", str(tmp_path / "lift.mcap"), "-q"]) in (0, 1)
    out = tmp_path / "r"
    assert main(["report", str(tmp_path / "lift.mcap"), "-o", str(out), "--html"]) == 0
    html = out / "report.html"
    text = html.read_text()
    assert not re.search(r'(src|href)="(?!data:)', text)            # self-contained: nothing by reference
    pngs = sorted(p.stem for p in out.glob("*.png") if p.stem != "summary")
    got = rendered(html)
    assert len(got["images"]) == len(pngs) == 6    # the quarter car: no roll, no pitch
    for alt, complete, w, h in got["images"]:
        assert complete and w > 0 and h > 0, alt
    tables = {name: (rows, cols) for name, rows, cols in got["tables"]}
    assert set(tables) == {"metrics", "simulations", "controller", "gain", "events"}
    assert tables["metrics"][0] == 1 + 3                              # header + nominal and two vertices
    assert "[model.uncertainty]" in text and "thesis_quarter_lqr" in text   # the scenario and the controller
    assert "vertex_" not in text


def test_one_sign_across_commands_with_the_seeds_once_beside_it(tmp_path, capsys):
    """The bench's SOF gain: ours (u = K y) is [-2066.18, -77.62] in synth, report and reproduce alike; the
    paper's own sign (u = -K y, K = [2066.18, 77.62]) is printed once beside it, named as the paper's."""
    from suspension_sim import resources
    from suspension_sim.artifact import load_artifact
    from suspension_sim.cli.synth import summary
    art = load_artifact(resources.folder("controllers") / "paper_bench_sof.json")
    assert art.K[0][0] == pytest.approx(-2066.18, abs=0.01)
    text = summary(art)
    assert "K (u = K y)" in text and "-2066.18" in text
    assert len(re.findall(r"(?<![-\d.])2066\.18", text)) == 1 and "the paper writes u = -K y" in text
    scenario = (resources.folder("scenarios") / "bench_sof_15s.toml").read_text()
    scenario = scenario.replace("duration = 15.0", "duration = 0.2").replace(
        'path = "../controllers/', f'path = "{resources.folder("controllers")}/')
    (tmp_path / "b.toml").write_text(scenario)
    assert main(["run", str(tmp_path / "b.toml"), "-o", str(tmp_path / "b.mcap"), "-q"]) in (0, 1)
    assert main(["report", str(tmp_path / "b.mcap"), "-o", str(tmp_path / "r"), "--html"]) == 0
    html = (tmp_path / "r" / "report.html").read_text()
    gain = html[html.index('data-name="gain"'):]
    gain = gain[:gain.index("</table>")]
    assert "-2066.18" in gain and "u = K y" in gain
    assert len(re.findall(r"(?<![-\d.])2066\.18", gain)) == 1 and "the paper writes u = -K y" in gain
