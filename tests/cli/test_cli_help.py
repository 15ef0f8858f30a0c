"""``python -m ilcframe --help`` lists the commands and every config on the search path, a user's included; a
search path entry Hydra cannot read is one error line saying what a config package must ship."""

from __future__ import annotations

from _support import ROOT, run_cli

USER = ROOT / "tests" / "user_conf"


def test_help_lists_resume_report_and_the_users_configs(tmp_path):
    p = run_cli(["--help", f"hydra.searchpath=[file://{USER}]"], cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    out = p.stdout
    assert "resume=DIR" in out and "report=DIR" in out and "-m KEY=A,B" in out
    groups = {line.split(":", 1)[0].strip(): line for line in out.splitlines() if line.startswith("  ") and ":" in line}
    assert "cut_hexagon" in groups["object"] and "asym_hexagon" in groups["object"]  # the user's beside the package's
    assert "cut_hexagon_tilt" in groups["task"]
    assert "finger" in out and "wholearm_asym_hexagon_roll" in out  # experiments (wrapped over lines)
    plain = run_cli(["--help"], cwd=tmp_path)
    assert plain.returncode == 0 and "cut_hexagon" not in plain.stdout


def test_a_search_path_package_that_cannot_be_imported_says_what_to_ship(tmp_path):
    for args in (["--help"], ["experiment=finger", "campaign.n_trials=1"]):
        p = run_cli([*args, "hydra.searchpath=[pkg://no_such_lab.conf]"], cwd=tmp_path)
        assert p.returncode == 2, (args, p.stdout, p.stderr)
        err = [line for line in p.stderr.splitlines() if line.startswith("error:")]
        assert len(err) == 1 and "hydra.searchpath" in err[0] and "__init__.py" in err[0], p.stderr
        assert "package-data" in err[0] and "Traceback" not in p.stderr
    p = run_cli(["experiment=finger", f"hydra.searchpath=[file://{tmp_path}/missing]"], cwd=tmp_path)
    assert p.returncode == 2 and "no such directory" in p.stderr
    assert not (tmp_path / "trials").exists()  # refused before Hydra made a run dir
