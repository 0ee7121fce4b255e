"""Where a package's data is read from: ``share/<package>/`` of a ROS 2 install space when the
package was installed there (colcon; found through ``ament_index_python``), else the files beside
the source (``./lgrhp setup``'s editable install), which training and ``./lgrhp polytopes`` rewrite.
"""
from __future__ import annotations

from pathlib import Path


def data_path(package: str, relative: str, source: Path) -> Path:
    """``<share of package>/<relative>`` if ``package`` is in the ament index, else ``source``."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:  # no ROS 2 at all: only the source tree can hold the data
        return Path(source)
    try:
        return Path(get_package_share_directory(package)) / relative
    except (PackageNotFoundError, LookupError, ValueError, OSError):  # OSError: no AMENT_PREFIX_PATH
        return Path(source)
