"""Where the package's data (config/: beams, scenes, the cost model) lives."""
from __future__ import annotations

from pathlib import Path

PACKAGE = 'flexbeam_sim'


def config_dir() -> Path:
    """
    Return the config directory of the package.

    That is the installed share/flexbeam_sim/config of a colcon install, else
    the source tree's config/.
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        from ament_index_python.packages import PackageNotFoundError
        try:
            installed = Path(get_package_share_directory(PACKAGE)) / 'config'
            if installed.is_dir():
                return installed
        except (PackageNotFoundError, OSError):   # OSError: no AMENT_PREFIX_PATH at all
            pass
    except ImportError:
        pass
    return Path(__file__).resolve().parent.parent / 'config'


def default_beam_file() -> Path:
    """Return the thesis's beam file, config/beam_thesis.yaml."""
    return config_dir() / 'beam_thesis.yaml'
