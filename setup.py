"""Build step: copy the robot model from models/ into the package, so non-editable installs find it."""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildWithModel(build_py):
    """`build_py` that also places models/*.xml under omniq/models/ in the build."""

    def run(self) -> None:
        super().run()
        target = Path(self.build_lib) / "omniq" / "models"
        target.mkdir(parents=True, exist_ok=True)
        for xml in sorted((Path(__file__).parent / "models").glob("*.xml")):
            shutil.copy2(xml, target / xml.name)


setup(cmdclass={"build_py": BuildWithModel})
