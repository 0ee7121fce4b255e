"""The ``setup()`` of every ament_python package of the repository (each package's setup.py
calls :func:`setup_package`; the metadata, dependencies and executables stay in its
pyproject.toml).

colcon (colcon-ros) builds a package through ``setup.py install``; for that build it also
installs what a ROS 2 workspace expects: the executables in ``lib/<package>/`` (where
``ros2 run`` looks), ``share/<package>/package.xml``, the package's marker in the ament index
(``share/ament_index/resource_index/packages/<package>``) and its data under
``share/<package>/`` (found at run time through ``ament_index_python``, see
``lgrhp_core.paths``). A wheel (``./lgrhp setup``'s editable pip install) gets none of these:
its executables go to the environment's ``bin/`` and its data is read where it lies, so data
that training or ``./lgrhp polytopes`` rewrites is never shadowed by a stale installed copy.
"""
from __future__ import annotations

import sys
from pathlib import Path

from setuptools import setup


def setup_package(package: str, share: dict[str, list[str]] | None = None) -> None:
    """``share``: {folder under share/<package>/: glob patterns relative to the package's folder}."""
    here = Path.cwd()  # setup.py runs in its package's folder (colcon and pip both do so)
    kwargs: dict = {}
    if not any(cmd in sys.argv for cmd in ("bdist_wheel", "editable_wheel")):
        data = [("share/ament_index/resource_index/packages", [f"resource/{package}"]),
                (f"share/{package}", ["package.xml"])]
        for folder, patterns in (share or {}).items():
            files = sorted(str(p.relative_to(here)) for pattern in patterns for p in here.glob(pattern) if p.is_file())
            data.append((f"share/{package}/{folder}", files))
        kwargs["data_files"] = data
        kwargs["options"] = {"install": {"install_scripts": f"$base/lib/{package}"},
                             "develop": {"script_dir": f"$base/lib/{package}"}}
    setup(**kwargs)
