"""Build hook: ship the top-level data folders inside the wheel as ``scenekit/_data/``.

``material_tables/`` and ``prompts/`` live at the top of the repository (they are data,
edited by people, not code). An editable install reads them in place; a wheel (``pip
install .``, pre-commit) gets a copy under ``scenekit/_data/`` that
``scenekit.resources`` falls back to.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

DATA_DIRS = ("material_tables", "prompts")


class BuildPyWithData(build_py):
    """``build_py`` that also copies the data folders into the built package."""

    def run(self) -> None:
        super().run()
        root = Path(__file__).resolve().parent
        for name in DATA_DIRS:
            target = Path(self.build_lib) / "scenekit" / "_data" / name
            if target.exists():
                shutil.rmtree(target)
            shutil.copytree(root / name, target)


setup(cmdclass={"build_py": BuildPyWithData})
