"""Expected errors: one line naming the file, key or value; exit code 2; no traceback."""
import os
import signal
import subprocess
import sys

import pytest

from scenario_files import artifact, quarter_step
from suspension_sim.cli import main

GOOD = """
[plant]
model = "thesis-quarter"
[plant.uncertainty]
M_s = 0.2
[design]
method = "h2-guaranteed-cost"
"""


def run(tmp_path, text, capsys):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    code = main(["synth", str(path), "-o", str(tmp_path / "out.json")])
    return code, capsys.readouterr()


@pytest.mark.parametrize("text, needle", [
    ("[plant\nmodel=", "malformed TOML"),
    (GOOD.replace("thesis-quarter", "thesis-moon"), "plant.model"),
    (GOOD.replace("M_s = 0.2", "M_x = 0.2"), "plant.uncertainty.M_x"),
    (GOOD + "\n[plant.parameters]\nM_c = 1\n[plant]\n", "malformed TOML"),   # table defined twice
    (GOOD.replace("[plant.uncertainty]", "[plant.parameters]\nM_c = -3.0\n[plant.uncertainty]"), "plant.parameters.M_c"),
    (GOOD.replace('method = "h2-guaranteed-cost"', 'method = "h3"'), "design.method"),
    (GOOD + "colour = 1\n", "design.colour"),
    (GOOD.replace("M_s = 0.2", "M_s = 1.5"), "plant.uncertainty.M_s"),
    (GOOD.replace('method = "h2-guaranteed-cost"', 'method = "mixed-h2-hinf"\ndisturbance = "road"\ngamma = 0.5'),
     "infeasible"),
])
def test_bad_spec_is_one_line_exit_2(tmp_path, capsys, text, needle):
    code, out = run(tmp_path, text, capsys)
    assert code == 2
    lines = out.err.strip().splitlines()
    assert lines[-1].startswith("error: ") and needle in lines[-1]
    assert "Traceback" not in out.err


def test_missing_file(tmp_path, capsys):
    assert main(["synth", str(tmp_path / "nope.toml")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_synth_writes_loadable_artifact(tmp_path, capsys):
    code, out = run(tmp_path, GOOD, capsys)
    assert code == 0 and "verified    yes" in out.out
    from suspension_sim.artifact import load_artifact
    art = load_artifact(tmp_path / "out.json")
    assert art.method == "h2-guaranteed-cost" and len(art.vertices) == 2 == len(art.vertex_norms)


def test_console_script_exit_code(tmp_path):
    res = subprocess.run([sys.executable, "-m", "suspension_sim.cli", "synth", str(tmp_path / "x.toml")],
                         capture_output=True, text=True)
    assert res.returncode == 2 and res.stderr.count("\n") == 1


def test_output_directory_is_created(tmp_path, capsys):
    path = tmp_path / "spec.toml"
    path.write_text(GOOD)
    assert main(["synth", str(path), "-o", str(tmp_path / "new" / "dir" / "a.json")]) == 0
    assert (tmp_path / "new" / "dir" / "a.json").exists()




def test_run_engine_flag(tmp_path, capsys):
    from suspension_sim import compiled
    auto = "batch" if compiled.unavailable() else "compiled"
    for delay, engine, code, needle in [("false", "batch", 0, "(batch engine)"),
                                        ("false", "auto", 0, f"({auto} engine)"),
                                        ("true", "compiled", 2, "error: engine: the compiled loop cannot run this")]:
        path = tmp_path / f"{engine}.toml"
        path.write_text(quarter_step(artifact("thesis_quarter_lqr", f"delay = {delay}"), 0.05))
        assert main(["run", str(path), "-q", "--engine", engine, "-o", str(tmp_path / f"{engine}.mcap")]) == code
        out = capsys.readouterr()
        assert needle in (out.out if code == 0 else out.err)


def test_a_closed_pipe_is_not_a_traceback(tmp_path):
    """``suspension-sim run ... | head -1``: the reader leaves early; no traceback, and the log is written."""
    path = tmp_path / "s.toml"
    path.write_text(quarter_step(artifact("thesis_quarter_lqr"), 0.05))
    cmd = [sys.executable, "-m", "suspension_sim.cli", "run", str(path), "-q", "-o", str(tmp_path / "s.mcap")]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.readline()
    proc.stdout.close()          # as head does after its line
    err = proc.stderr.read()
    assert proc.wait() == 0 and "Traceback" not in err
    assert (tmp_path / "s.mcap").stat().st_size > 0


def test_a_signal_inside_an_extension_modules_import_is_an_interrupt(monkeypatch, tmp_path, capsys):
    """pybind11 turns an exception raised while a module initializes (our handler's KeyboardInterrupt, from a
    signal landing in a lazy import of mujoco or scipy mid-command) into ``ImportError: initialization
    failed``: after a signal that is the interrupt, one line and exit 143; without one it stays an error."""
    import suspension_sim.cli.inspect as inspect_command

    def import_interrupted_by_sigterm(args):
        try:
            os.kill(os.getpid(), signal.SIGTERM)   # our handler raises KeyboardInterrupt here
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None   # what pybind11's module init reports
        return 0

    monkeypatch.setattr(inspect_command, "run", import_interrupted_by_sigterm)
    assert main(["inspect", str(tmp_path / "any.mcap")]) == 143
    assert capsys.readouterr().err == "error: interrupted\n"

    def import_fails(args):
        raise ImportError("initialization failed")

    monkeypatch.setattr(inspect_command, "run", import_fails)
    with pytest.raises(ImportError):
        main(["inspect", str(tmp_path / "any.mcap")])
