"""An install carries every data file the code reads: each non-Python file of the packages matches
the package data of pyproject.toml (a non-editable install once lacked the calibration reports)."""

from __future__ import annotations

import fnmatch
import tomllib

from helpers import REPO


def test_every_data_file_of_the_packages_is_installed():
    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    dirs = {package: REPO / config.get("package-dir", {}).get(package, package.replace(".", "/"))
            for package in config["packages"]}
    missing = []
    for package, root in dirs.items():
        patterns = config["package-data"].get(package, [])
        for path in root.rglob("*"):
            relative = path.relative_to(root).as_posix()
            if (path.is_dir() or path.suffix in (".py", ".pyc") or "__pycache__" in path.parts
                    or any(relative.startswith(other.relative_to(root).as_posix() + "/")
                           for other in dirs.values() if other != root and other.is_relative_to(root))):
                continue
            if not any(fnmatch.fnmatch(relative, pattern) for pattern in patterns):
                missing.append(f"{package}: {relative}")
    assert not missing, "not in [tool.setuptools.package-data]: " + ", ".join(missing)
