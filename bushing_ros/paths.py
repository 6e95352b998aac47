"""Where the package's shipped files (config/, programs, examples) are, source tree or install."""

import sys
from pathlib import Path

PACKAGE = "bushing_ros"


def share_dir() -> Path:
    """The package's share directory: the source checkout when run from it, else the install."""
    source = Path(__file__).resolve().parent.parent
    if (source / "config" / "table2_axial.yaml").is_file():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PACKAGE))
    except Exception:  # no ament index (plain pip install): data_files land under the prefix
        return Path(sys.prefix) / "share" / PACKAGE


def config_path(*parts: str) -> Path:
    """The path of `config/<parts...>` in the share directory (source tree or install)."""
    return share_dir().joinpath("config", *parts)


def default_params() -> Path:
    """The paper's Table 2 parameter file (config/table2_axial.yaml): the default model."""
    return config_path("table2_axial.yaml")
