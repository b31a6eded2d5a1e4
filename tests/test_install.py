"""The built wheel, installed into a fresh venv: envs/ and experiments/ import by their installed
names (demoppo_jax.envs, demoppo_jax.experiments), with their data files, and no generic
top-level package lands in site-packages."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

CHECK = """
import importlib.util, pathlib, sys
import demoppo_jax, demoppo_jax.envs as envs
from demoppo_jax.experiments import common, run, schema  # noqa: F401
from demoppo_jax.experiments.make_demos import main  # noqa: F401
site = pathlib.Path(demoppo_jax.__file__).parents[1]
assert site.name == "site-packages", demoppo_jax.__file__
assert pathlib.Path(envs.__file__).is_relative_to(site), envs.__file__
for generic in ("envs", "experiments"):
    assert importlib.util.find_spec(generic) is None, generic
print(sorted(envs.names()))
for xml in ("inmoov/xmls/inmoov.xml", "swimmer/xmls/swimmer.xml"):
    assert (pathlib.Path(envs.__file__).parent / xml).is_file(), xml
common.run_compose_app("config", lambda c: print(c.env.name, c.ppo.num_envs),
                       ["env=inmoov", "preset=paper"])
"""


def _packages_in_checkout() -> set[str]:
    """Every package folder of demoppo_jax/, envs/, experiments/, by its installed name."""
    names = set()
    for top, name in (
        ("demoppo_jax", "demoppo_jax"),
        ("envs", "demoppo_jax.envs"),
        ("experiments", "demoppo_jax.experiments"),
    ):
        for init in (REPO / top).rglob("__init__.py"):
            rel = init.parent.relative_to(REPO / top).parts
            names.add(".".join((name, *rel)))
    return names


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    src = out / "src"  # a copy: setuptools builds in the source tree (build/, *.egg-info)
    skip = shutil.ignore_patterns("__pycache__", "*.egg-info", "results", "build")
    for name in ("demoppo_jax", "envs", "experiments"):
        shutil.copytree(REPO / name, src / name, ignore=skip)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, src / name)
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
         "-w", str(out), str(src)],
        check=True, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    (whl,) = out.glob("demoppo_jax-*.whl")
    return whl


def test_wheel_holds_every_package_under_its_installed_name(wheel):
    files = zipfile.ZipFile(wheel).namelist()
    tops = {f.split("/")[0] for f in files if not f.split("/")[0].endswith(".dist-info")}
    assert tops == {"demoppo_jax"}, tops
    packaged = {os.path.dirname(f).replace("/", ".") for f in files if f.endswith("__init__.py")}
    assert packaged == _packages_in_checkout()  # pyproject.toml's package list is complete
    assert "demoppo_jax/experiments/conf/config.yaml" in files
    assert "demoppo_jax/envs/jaka/xmls/scene.xml" in files


def test_fresh_venv_imports_installed_names(wheel, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    purelib = "import sysconfig; print(sysconfig.get_path('purelib'))"
    site = Path(subprocess.check_output([py, "-c", purelib], text=True).strip())
    # the dependencies from this venv's site-packages (a path line: its .pth files, among them
    # the editable install's finder, are not run)
    (site / "deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
         "--no-index", str(wheel)],
        check=True, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    res = subprocess.run([py, "-c", CHECK], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]
    lines = res.stdout.strip().splitlines()
    assert "'jaka'" in lines[-2] and "'swimmer'" in lines[-2]
    assert lines[-1] == "inmoov 4"


def test_no_code_imports_the_checkout_folder_names():
    """Run from the checkout's root, ``import envs`` would work and hide a missed rename."""
    bad = re.compile(r"^\s*\"?(from|import) (envs|experiments)\b", re.M)
    hits = []
    for top in ("demoppo_jax", "envs", "experiments", "tests", "bench", "notebooks", "docs"):
        for f in (REPO / top).rglob("*"):
            if f.suffix in (".py", ".ipynb", ".md", ".sh") and "results" not in f.parts:
                hits += [f"{f.relative_to(REPO)}: {m.group(0).strip()}"
                         for m in bad.finditer(f.read_text())]  # fmt: skip
    assert not hits, hits


def test_importing_the_package_starts_no_backend():
    """Importing every module leaves JAX's backends unstarted, so XLA_FLAGS or a platform set
    after the import still apply (the test suite's cheap compile flags rely on it)."""
    code = (
        "import os\n"
        "import demoppo_jax.train, demoppo_jax.envs, demoppo_jax.demos, demoppo_jax.checkpoint\n"
        "from demoppo_jax.experiments import run, report, evaluate, make_demos  # noqa: F401\n"
        "os.environ['XLA_FLAGS'] += ' --xla_force_host_platform_device_count=3'\n"
        "import jax\n"
        "assert jax.device_count() == 3, f'a backend started at import: {jax.devices()}'\n"
    )
    env = dict(os.environ, JAX_PLATFORMS="cpu", XLA_FLAGS=os.environ.get("XLA_FLAGS", ""))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env=env)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
