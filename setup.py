"""What pyproject.toml cannot say: two files that the wheel gets besides the package.

* ``ltlcert/experiments/*.toml``: the paper's configs (``experiments/*.toml`` of the
  checkout), so that ``ltlcert reproduce`` finds them when installed from a wheel
  (``ltlcert.reproduce.jobs.resolve_config``);
* ``ltlcert-gymnasium.pth`` in site-packages: registers ``ltlcert/Car-v0`` when gymnasium is
  imported (``ltlcert/_gym_plugin.py``; gymnasium >= 1.0 loads no entry-point plugins).

An editable install gets neither: it finds the configs in the checkout, and registers the
gymnasium id on ``import ltlcert.envs.gym``.
"""

import glob
import os

from setuptools import setup
from setuptools.command.build_py import build_py

PTH = "ltlcert-gymnasium.pth"


class BuildPy(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        dest = os.path.join(self.build_lib, "ltlcert", "experiments")
        self.mkpath(dest)
        for src in sorted(glob.glob("experiments/*.toml")):
            self.copy_file(src, os.path.join(dest, os.path.basename(src)))
        with open(os.path.join(self.build_lib, PTH), "w", encoding="utf-8") as fh:
            fh.write("import ltlcert._gym_plugin\n")


setup(cmdclass={"build_py": BuildPy})
