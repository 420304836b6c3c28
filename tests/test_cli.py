"""The `mjx-gait` command: subcommands, shipped experiments by name, fast --help (no JAX
import before argparse), and the parsers agreeing with the modules they stand in for."""

import subprocess
import sys
import time
from pathlib import Path

import pytest

from mjx_gait import cli, experiments

ROOT = Path(__file__).resolve().parents[1]


def _mjx_gait(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mjx_gait", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


def test_help_imports_no_jax_and_lists_the_commands():
    code = ("import sys\nfrom mjx_gait import cli\n"
            "for argv in ([ '--help'], ['run', '--help'], ['evaluate', '--help'],"
            " ['report', '--help']):\n"
            "    try:\n        cli.main(argv)\n    except SystemExit:\n        pass\n"
            "assert 'jax' not in sys.modules and 'mujoco' not in sys.modules, 'heavy import'\n")
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr[-2000:]
    assert time.perf_counter() - t < 5.0  # ~0.1 s alone; generous for a loaded 2-core CI box
    for name in cli.COMMANDS:
        assert name in p.stdout
    assert "quick" in p.stdout and "eval.randomize.friction" in p.stdout


@pytest.mark.parametrize("command", ["run", "evaluate", "replay"])
def test_module_entry_points_answer_help_without_jax(command):
    """`python -m mjx_gait.<command> --help` is the command's fast parser (its own prog name),
    run before the module's JAX and MuJoCo imports; a usage error exits 2 the same way."""
    code = ("import runpy, sys\n"
            f"sys.argv = ['x', *sys.argv[1:]]\n"
            "try:\n"
            f"    runpy.run_module('mjx_gait.{command}', run_name='__main__')\n"
            "except SystemExit as e:\n"
            "    print('exit', e.code)\n"
            "assert 'jax' not in sys.modules and 'mujoco' not in sys.modules, 'heavy import'\n")
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code, "--help"], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, p.stderr[-2000:]
    assert time.perf_counter() - t < 5.0  # ~0.1 s alone (JAX's import alone takes 3-5 s)
    assert p.stdout.startswith(f"usage: python -m mjx_gait.{command}")
    assert p.stdout.strip().endswith("exit 0")
    p = subprocess.run([sys.executable, "-c", code, "--no-such-option"], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip() == "exit 2"
    assert f"python -m mjx_gait.{command}: error:" in p.stderr, p.stderr


def test_unknown_command_and_bad_usage_exit_2():
    p = _mjx_gait("frobnicate")
    assert p.returncode == 2 and "frobnicate" in p.stderr
    p = _mjx_gait("evaluate")  # --genome is required
    assert p.returncode == 2 and "--genome" in p.stderr


def test_experiments_found_by_name_or_path(tmp_path):
    assert {"quick", "paper"} <= set(experiments.names())
    assert experiments.find("quick") == experiments.DIR / "quick.yaml"
    assert experiments.find("experiments/paper.yaml").is_file()  # from any directory
    own = tmp_path / "quick.yaml"
    own.write_text("name: mine\n")
    assert experiments.find(own) == own  # an existing file wins over the shipped one
    assert not experiments.find("no_such_experiment").is_file()
    # the checkout's experiments/ is the package's directory (README and CI paths)
    assert (ROOT / "experiments" / "quick.yaml").resolve() == experiments.DIR / "quick.yaml"


@pytest.mark.slow
def test_run_by_name_from_another_directory_validates_the_config(tmp_path):
    """`mjx-gait run quick` from a directory without experiments/: the shipped config is
    found and validated (a bad override is named, exit 2, nothing written)."""
    p = _mjx_gait("run", "quick", "--set", "eval.randomize.friction=[2,1]", "--out",
                  str(tmp_path / "out"), cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert p.stderr.strip() == ("error: eval.randomize.friction: must be [lo, hi] with "
                                "0 < lo <= hi <= 3, got [2, 1]")
    assert not (tmp_path / "out").exists()
    p = _mjx_gait("run", "no_such_experiment", cwd=tmp_path)
    assert p.returncode == 2 and "shipped experiments: " in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def test_constants_agree_with_the_modules():
    from mjx_gait.opt import optimizer
    from mjx_gait.sim import physics

    assert cli.BACKENDS == physics.BACKENDS
    assert cli.ALGORITHMS == tuple(optimizer.REGISTRY)


@pytest.mark.slow
def test_report_of_a_non_run_exits_2(tmp_path):
    p = _mjx_gait("report", str(tmp_path))
    assert p.returncode == 2 and "results.csv" in p.stderr


@pytest.mark.slow
@pytest.mark.skipif(not (ROOT / "benchmarks" / "compare.py").is_file(), reason="no checkout")
def test_compare_help_runs_the_benchmark_script():
    p = _mjx_gait("compare", "--help")
    assert p.returncode == 0 and "--algorithms" in p.stdout
