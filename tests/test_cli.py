"""The command line: run a scene file, reproduce, and one-line errors with exit status 2."""

from __future__ import annotations

import subprocess
import sys

import chaosfil as cf
from chaosfil.cli import main


def test_cli_run_writes_netcdf(tmp_path):
    scene = cf.Scene(cf.CellularFlow(1.0), ic=cf.RandomIC(3, seed=1), t_end=2.0,
                     dt_sample=0.5)
    path = tmp_path / "s.toml"
    scene.to_toml(path)
    assert main(["run", str(path), "-o", str(tmp_path / "o.nc"), "--no-progress"]) == 0
    ds = cf.read_netcdf(tmp_path / "o.nc")
    assert ds.sizes["member"] == 3 and cf.Scene.from_toml(ds.attrs["scene"]) == scene


def test_cli_bad_input_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('t_end = 10.0\n[flow]\ngamma = -1.0\n')
    p = subprocess.run([sys.executable, "-m", "chaosfil", "run", str(bad), "-o",
                        str(tmp_path / "o.nc")], capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "gamma" in lines[0] and "Traceback" not in p.stderr, p.stderr


def test_cli_help():
    p = subprocess.run([sys.executable, "-m", "chaosfil", "--help"], capture_output=True,
                       text=True)
    assert p.returncode == 0 and "reproduce" in p.stdout and "run" in p.stdout
