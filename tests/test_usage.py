"""The README's Usage lines, as a new user copies them on a fresh clone.

Every ``experiments.run`` / ``make_demos`` line composes and validates (its overrides name real
keys with allowed values) without training; a DemoPPO line finds its demonstrations (a file, or a
shipped expert to record them from on first use). The cheap lines run for real. A line with a
placeholder run directory must be listed in ``PLACEHOLDERS``, so a new Usage line is either
checked or named here.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from demoppo_jax import demos as demos_lib
from demoppo_jax.experiments import common, schema
from demoppo_jax.experiments.make_demos import shipped_expert

ROOT = Path(__file__).resolve().parents[1]
# lines naming a run directory the reader has to substitute (the README shows the form)
PLACEHOLDERS = ("resume=runs/hopper/2026", "init_from=runs/jaka/x", "checkpoint=runs/hopper/...",
                "experiments.report runs/hopper/x")  # fmt: skip


def usage_lines() -> list[list[str]]:
    """The README's Usage block as argv lists (continuations joined, comments dropped)."""
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Usage\n\n```bash\n(.*?)```", text, re.S).group(1)
    block = block.replace("\\\n", " ")
    return [shlex.split(line, comments=True) for line in block.splitlines() if line.strip()]


LINES = usage_lines()


def _module(argv: list[str]) -> str:
    assert argv[:2] == ["python", "-m"], argv
    return argv[2]


def _id(argv: list[str]) -> str:
    return " ".join(argv[2:])[:70]


def test_usage_block_is_found_and_every_line_is_a_known_command():
    assert len(LINES) >= 10
    known = {"experiments.run", "experiments.evaluate", "experiments.make_demos",
             "experiments.inspect_demos", "experiments.report"}  # fmt: skip
    assert {_module(a) for a in LINES} <= known
    for p in PLACEHOLDERS:  # each placeholder still names a line (no stale entry)
        assert any(p in " ".join(a) for a in LINES), p


def _validate_run(args: list[str]) -> None:
    def check(cfg):
        config = schema.to_train_config(cfg)
        config.validate()
        if max(config.ratios) > 0 and not config.lfd.demos:
            path = demos_lib.default_path(config.env, root=ROOT / "demos")
            assert path.exists() or shipped_expert(config.env, ROOT / "demos"), (
                f"{config.env}: neither {path} nor a shipped expert to record it from"
            )

    schema.register()
    common.run_compose_app("config", check, args)


@pytest.mark.parametrize("argv", LINES, ids=_id)
def test_usage_line_composes_and_validates(argv):
    line = " ".join(argv)
    if any(p in line for p in PLACEHOLDERS) or "--cfg" in argv:
        pytest.skip("placeholder run directory" if "--cfg" not in argv else "run below")
    module, args = _module(argv), argv[3:]
    if module == "experiments.run":
        _validate_run(args)
    elif module == "experiments.make_demos":
        schema.register()
        common.run_compose_app("make_demos", lambda cfg: None, args)
    elif module == "experiments.inspect_demos":
        assert (ROOT / args[0]).is_file(), args[0]
    else:
        pytest.fail(f"no check for {line}")


def _run_from_root(argv: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *argv[1:]], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)  # fmt: skip


def test_cfg_job_line_prints_the_resolved_config():
    (argv,) = [a for a in LINES if "--cfg" in a]
    res = _run_from_root(argv)
    assert res.returncode == 0, res.stderr[-2000:]
    for key in ("ppo:", "lfd:", "num_envs: 4", "total_steps:"):
        assert key in res.stdout, key


def test_inspect_demos_line_prints_and_plots(tmp_path):
    (argv,) = [a for a in LINES if _module(a) == "experiments.inspect_demos"]
    argv = [tmp_path / "returns.png" if a.endswith(".png") else a for a in argv]
    res = _run_from_root([str(a) for a in argv])
    assert res.returncode == 0, res.stderr[-2000:]
    assert "40" in res.stdout and (tmp_path / "returns.png").stat().st_size > 1000
