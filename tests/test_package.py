"""The package as a user installs it: a wheel built from this tree,
installed into a fresh venv outside the checkout, carries the paper's configs (``ltlcert
reproduce --dry-run`` finds them), LICENSE, and the gymnasium hook
(``gymnasium.make("ltlcert/Car-v0")`` without importing ltlcert). Nothing is downloaded:
the wheel is built without build isolation, and the venv reaches the dependencies through
this interpreter's site-packages (a path line in a .pth file, which does not process that
directory's own .pth files, so an editable install of the checkout stays invisible)."""

import os
import shutil
import site
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FILES = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "LICENSE", "CITATION.cff")


def _run(args, **kw):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run(args, env=env, capture_output=True, text=True, timeout=120, **kw)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout


def _version() -> str:
    """``__version__`` as ltlcert/__init__.py writes it (the one place it is written)."""
    import re

    text = (ROOT / "ltlcert" / "__init__.py").read_text()
    return re.search(r'^__version__ = "([^"]+)"$', text, re.M).group(1)


def test_the_version_is_written_once():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in meta["project"] and "version" in meta["project"]["dynamic"]
    assert meta["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "ltlcert.__version__"}
    import ltlcert

    assert ltlcert.__version__ == _version()


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("pkg")
    src = tmp / "src"
    shutil.copytree(ROOT / "ltlcert", src / "ltlcert",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (src / "experiments").mkdir()
    for f in (ROOT / "experiments").glob("*.toml"):
        shutil.copy(f, src / "experiments")
    for name in FILES:
        shutil.copy(ROOT / name, src)
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
          "--no-index", "-q", "-w", str(tmp / "dist"), str(src)])
    wheel = next((tmp / "dist").glob("ltlcert-*.whl"))
    venv = tmp / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    python = venv / "bin" / "python"
    purelib = Path(_run([str(python), "-c",
                         "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).strip())
    deps = [p for p in site.getsitepackages() + [sysconfig.get_paths()["purelib"]]
            if Path(p).is_dir()]
    (purelib / "_ltlcert_test_deps.pth").write_text("\n".join(dict.fromkeys(deps)) + "\n")
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps",
          "--no-index", "-q", str(wheel)])
    return wheel, venv, tmp


@pytest.mark.slow
def test_the_wheel_carries_configs_license_and_the_gymnasium_hook(installed):
    import zipfile

    names = zipfile.ZipFile(installed[0]).namelist()
    configs = sorted(p.name for p in (ROOT / "experiments").glob("*.toml"))
    assert sorted(n.split("/")[-1] for n in names
                  if n.startswith("ltlcert/experiments/")) == configs
    assert "ltlcert-gymnasium.pth" in names
    assert any(n.endswith("/LICENSE") for n in names)


@pytest.mark.slow
def test_reproduce_dry_run_finds_the_configs_outside_the_checkout(installed):
    _, venv, tmp = installed
    out = _run([str(venv / "bin" / "ltlcert"), "reproduce", "--dry-run", "--work",
                str(tmp / "work")], cwd=tmp)
    for stem in ("example1", "example2", "example3_case1", "example3_case2"):
        assert f"todo  satisfiable/{stem}" in out and f"todo  train/{stem}/uniform/s2" in out
    assert not (tmp / "work").exists()                          # a dry run writes nothing


@pytest.mark.slow
def test_gymnasium_make_works_without_importing_ltlcert(installed):
    _, venv, tmp = installed
    code = ("import sys, gymnasium\n"
            "env = gymnasium.make('ltlcert/Car-v0')\n"
            "print(env.reset(seed=0)[0].shape)\n"
            "v = gymnasium.make_vec('ltlcert/Car-v0', num_envs=3,\n"
            "                       vectorization_mode='vector_entry_point')\n"
            "print(type(v).__name__, v.reset(seed=0)[0].shape)\n"
            "import ltlcert; print(ltlcert.__file__)")
    out = _run([str(venv / "bin" / "python"), "-c", code], cwd=tmp).split("\n")
    assert out[:2] == ["(8,)", "LtlcertCarVectorEnv (3, 8)"]
    assert out[2].startswith(str(venv))                      # the wheel's, not the checkout's
    # The hook costs nothing at interpreter start: no gymnasium, no numpy before needed.
    out = _run([str(venv / "bin" / "python"), "-c",
                "import sys; print(sorted({'gymnasium', 'numpy'} & set(sys.modules)))"],
               cwd=tmp)
    assert out.strip() == "[]"


def test_license_and_citation():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert meta["license"] == {"text": "MIT"}
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in text
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert cff["version"] == _version() and cff["license"] == "MIT"
    assert {"message", "title", "authors"} <= set(cff)
    paper = cff["references"][0]
    assert paper["title"].startswith("Continuous Motion Planning with Temporal Logic")
    assert [a["family-names"] for a in paper["authors"]] == ["Wang", "Li", "Smith", "Liu"]


@pytest.mark.slow
def test_the_wheel_trains_a_shipped_config_by_name(installed):
    """Outside the checkout, `ltlcert train example1` finds the wheel's config; the wheel
    carries py.typed and its version; the description is the README."""
    import zipfile

    wheel, venv, tmp = installed
    names = zipfile.ZipFile(wheel).namelist()
    assert "ltlcert/py.typed" in names
    meta = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith("/METADATA")))
    assert f"Version: {_version()}" in meta.decode()
    assert (ROOT / "README.md").read_text().split("\n")[0] in meta.decode()
    run = tmp / "train"
    run.mkdir()
    _run([str(venv / "bin" / "ltlcert"), "train", "example1", "--steps", "100", "--out",
          "run", "--no-progress"], cwd=run)
    assert (run / "run" / "config.json").is_file() and (run / "run" / "checkpoint.pt").is_file()
    out = _run([str(venv / "bin" / "python"), "-c",
                "import gymnasium; e = gymnasium.make('ltlcert:ltlcert/Car-v0'); "
                "print(e.reset(seed=0)[0].shape)"], cwd=tmp)
    assert out.strip() == "(8,)"
